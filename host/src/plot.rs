//! Field plots: the three axes over time, one panel each, as SVG or PNG
//! (chosen by the file's extension).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

/// One field sample: time in s and the field per axis in mT.
pub type Point = (f64, [f32; 3]);

/// Most points drawn per axis; longer series are reduced to a min/max
/// envelope per bucket, which keeps every edge of a square wave visible.
pub const MAX_POINTS: usize = 4000;

/// Why a plot could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The extension is not `.svg` or `.png`.
    #[error("unknown plot format for {0}; use a .svg or .png file name")]
    Format(String),
    /// Nothing to plot.
    #[error("no samples to plot")]
    Empty,
    /// The drawing backend failed.
    #[error("cannot draw {path}: {reason}")]
    Draw {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// The drawn plot could not be written to its file.
    #[error("cannot write the plot to {path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// What the OS said.
        source: std::io::Error,
    },
}

/// The file formats a plot can be written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics (`.svg`).
    Svg,
    /// A bitmap (`.png`).
    Png,
}

/// The format `path` asks for by its extension, so that a wrong name is
/// refused before anything is computed or run.
pub fn format_of(path: &Path) -> Result<Format, PlotError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => Ok(Format::Svg),
        Some("png") => Ok(Format::Png),
        _ => Err(PlotError::Format(path.display().to_string())),
    }
}

/// Reduces `points` on axis `axis` to at most about [`MAX_POINTS`]: for each
/// bucket, its minimum and maximum in time order.
fn envelope(points: &[Point], axis: usize) -> Vec<(f64, f64)> {
    if points.len() <= MAX_POINTS {
        return points.iter().map(|p| (p.0, p.1[axis] as f64)).collect();
    }
    let bucket = points.len().div_ceil(MAX_POINTS / 2);
    let mut out = Vec::with_capacity(MAX_POINTS + 2);
    for chunk in points.chunks(bucket) {
        let (mut lo, mut hi) = (&chunk[0], &chunk[0]);
        for p in chunk {
            if p.1[axis] < lo.1[axis] {
                lo = p;
            }
            if p.1[axis] > hi.1[axis] {
                hi = p;
            }
        }
        let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
        out.push((a.0, a.1[axis] as f64));
        if b.0 != a.0 {
            out.push((b.0, b.1[axis] as f64));
        }
    }
    out
}

/// Plots `points` to `path` with `title`; `limits_mt` draws each axis's
/// limit as dashed lines.
///
/// The plot is drawn in memory and then written in one go, so a failure to
/// write is the operating system's own error, and a file that cannot be
/// written is not left half drawn.
pub fn fields(
    path: &Path,
    title: &str,
    points: &[Point],
    limits_mt: [f32; 3],
) -> Result<(), PlotError> {
    let format = format_of(path)?;
    if points.is_empty() {
        return Err(PlotError::Empty);
    }
    let draw_err = |e: String| PlotError::Draw {
        path: path.display().to_string(),
        reason: e,
    };
    let (w, h) = (1000u32, 750u32);
    let bytes = match format {
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                draw(&root, title, points, limits_mt).map_err(draw_err)?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            svg.into_bytes()
        }
        Format::Png => {
            let mut rgb = vec![0u8; (w * h * 3) as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                draw(&root, title, points, limits_mt).map_err(draw_err)?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            let mut png = Vec::new();
            let mut encoder = png::Encoder::new(&mut png, w, h);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            encoder
                .write_header()
                .and_then(|mut writer| writer.write_image_data(&rgb))
                .map_err(|e| draw_err(e.to_string()))?;
            png
        }
    };
    std::fs::write(path, bytes).map_err(|source| PlotError::Write {
        path: path.display().to_string(),
        source,
    })
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    points: &[Point],
    limits_mt: [f32; 3],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(e)?;
    let panels = root.split_evenly((3, 1));
    let t0 = points.first().map_or(0.0, |p| p.0);
    let t1 = points.last().map_or(1.0, |p| p.0).max(t0 + 1e-3);
    let colours = [
        RGBColor(200, 40, 40),
        RGBColor(30, 130, 40),
        RGBColor(40, 70, 200),
    ];
    for (axis, panel) in panels.iter().enumerate() {
        let limit = limits_mt[axis] as f64;
        let series = envelope(points, axis);
        let peak = series.iter().fold(0.0f64, |m, p| m.max(p.1.abs()));
        let span = (peak.max(1.0) * 1.1).min(limit * 1.1).max(peak * 1.05);
        let mut chart = ChartBuilder::on(panel)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, -span..span)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(if axis == 2 { "t (s)" } else { "" })
            .y_desc(format!("B{} (mT)", ["x", "y", "z"][axis]))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e)?;
        if limit <= span {
            for l in [limit, -limit] {
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(t0, l), (t1, l)],
                        6,
                        4,
                        BLACK.mix(0.4).stroke_width(1),
                    ))
                    .map_err(e)?;
            }
        }
        chart
            .draw_series(LineSeries::new(series, colours[axis].stroke_width(2)))
            .map_err(e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_extremes_of_long_series() {
        let points: Vec<Point> = (0..100_000)
            .map(|i| {
                let v = if (i / 1000) % 2 == 0 { 10.0 } else { -10.0 };
                (i as f64 * 1e-4, [v, 0.0, 0.0])
            })
            .collect();
        let e = envelope(&points, 0);
        assert!(e.len() <= MAX_POINTS + 2);
        assert!(e.iter().any(|p| p.1 == 10.0) && e.iter().any(|p| p.1 == -10.0));
        assert!(e.windows(2).all(|w| w[0].0 <= w[1].0));
    }
}
