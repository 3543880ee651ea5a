//! Plots of a run: the path of each module coloured by its state, and the
//! field over time, as PNG or SVG (plotters).
//!
//! The same drawing code serves both formats; the file's format is chosen by
//! the function called, not by its extension.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::robot::world::Sample;

/// Size of every plot, pixels.
pub const SIZE: (u32, u32) = (900, 700);

/// Colour of State \[0\] on the path.
const CLOSED: RGBColor = RGBColor(31, 119, 180);
/// Colour of State \[1\] on the path.
const OPEN: RGBColor = RGBColor(214, 39, 40);
/// Colours of Bx, By, Bz.
const AXES: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
];

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// There is nothing to plot.
    #[error("no samples to plot")]
    Empty,
    /// There is no module in the samples (a coil-only scene has no path).
    #[error("the samples hold no module")]
    NoModule,
    /// The backend failed (file, font or encoding).
    #[error("plot backend: {0}")]
    Backend(String),
}

fn backend<E: std::error::Error>(e: E) -> PlotError {
    PlotError::Backend(e.to_string())
}

/// Path of every module (global x, y in mm), coloured by state, as PNG.
pub fn trajectory_png(path: &Path, samples: &[Sample]) -> Result<(), PlotError> {
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    draw_trajectory(&root, samples)?;
    root.present().map_err(backend)
}

/// Path of every module, coloured by state, as SVG.
pub fn trajectory_svg(path: &Path, samples: &[Sample]) -> Result<(), PlotError> {
    let root = SVGBackend::new(path, SIZE).into_drawing_area();
    draw_trajectory(&root, samples)?;
    root.present().map_err(backend)
}

/// The global field (mT) over time, as PNG.
pub fn fields_png(path: &Path, samples: &[Sample]) -> Result<(), PlotError> {
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    draw_fields(&root, &field_series(samples))?;
    root.present().map_err(backend)
}

/// The global field (mT) over time, as SVG.
pub fn fields_svg(path: &Path, samples: &[Sample]) -> Result<(), PlotError> {
    let root = SVGBackend::new(path, SIZE).into_drawing_area();
    draw_fields(&root, &field_series(samples))?;
    root.present().map_err(backend)
}

/// Field time series `(t s, [Bx, By, Bz] mT)` from samples.
pub fn field_series(samples: &[Sample]) -> Vec<(f64, [f64; 3])> {
    samples
        .iter()
        .map(|s| (s.t_s, s.b_t.map(|b| b * 1e3)))
        .collect()
}

/// A range around `lo..hi` with a margin, never empty.
fn padded(lo: f64, hi: f64) -> std::ops::Range<f64> {
    let span = (hi - lo).max(1.0);
    (lo - 0.08 * span)..(hi + 0.08 * span)
}

/// Draws the paths onto any plotters drawing area.
pub fn draw_trajectory<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    samples: &[Sample],
) -> Result<(), PlotError> {
    if samples.is_empty() {
        return Err(PlotError::Empty);
    }
    let n = samples[0].modules.len();
    if n == 0 {
        return Err(PlotError::NoModule);
    }
    let pts = |i: usize| {
        samples
            .iter()
            .filter_map(move |s| s.modules.get(i))
            .map(|m| (m.x_m * 1e3, m.y_m * 1e3, m.state))
    };
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for i in 0..n {
        for (x, y, _) in pts(i) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    // Equal scales on both axes, so a right angle looks like one.
    let span = (x1 - x0).max(y1 - y0).max(1.0);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    root.fill(&WHITE).map_err(backend)?;
    let mut chart = ChartBuilder::on(root)
        .caption("Path (blue: State [0], red: State [1])", ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(
            padded(cx - 0.5 * span, cx + 0.5 * span),
            padded(cy - 0.5 * span, cy + 0.5 * span),
        )
        .map_err(backend)?;
    chart
        .configure_mesh()
        .x_desc("global x (mm)")
        .y_desc("global y (mm)")
        .draw()
        .map_err(backend)?;
    for i in 0..n {
        let p: Vec<_> = pts(i).collect();
        for w in p.windows(2) {
            let colour = if w[1].2 == 0 { CLOSED } else { OPEN };
            chart
                .draw_series(LineSeries::new(
                    [(w[0].0, w[0].1), (w[1].0, w[1].1)],
                    colour.stroke_width(3),
                ))
                .map_err(backend)?;
        }
        if let (Some(first), Some(last)) = (p.first(), p.last()) {
            chart
                .draw_series([
                    Circle::new((first.0, first.1), 5, BLACK.filled()),
                    Circle::new((last.0, last.1), 5, BLACK.stroke_width(2)),
                ])
                .map_err(backend)?;
        }
    }
    Ok(())
}

/// Draws `(t, [Bx, By, Bz])` series (mT) onto any plotters drawing area.
pub fn draw_fields<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    series: &[(f64, [f64; 3])],
) -> Result<(), PlotError> {
    let (Some(first), Some(last)) = (series.first(), series.last()) else {
        return Err(PlotError::Empty);
    };
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for (_, b) in series {
        for v in b {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    root.fill(&WHITE).map_err(backend)?;
    let t_end = if last.0 > first.0 {
        last.0
    } else {
        first.0 + 1.0
    };
    let mut chart = ChartBuilder::on(root)
        .caption("Field at the robot", ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(first.0..t_end, padded(lo, hi))
        .map_err(backend)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("field (mT)")
        .draw()
        .map_err(backend)?;
    for (k, name) in ["Bx", "By", "Bz"].iter().enumerate() {
        let colour = AXES[k];
        chart
            .draw_series(LineSeries::new(
                series.iter().map(|(t, b)| (*t, b[k])),
                colour.stroke_width(2),
            ))
            .map_err(backend)?
            .label(*name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(backend)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::world::ModuleSample;

    fn samples() -> Vec<Sample> {
        (0..50)
            .map(|k| {
                let t = k as f64 * 0.01;
                Sample {
                    t_s: t,
                    b_t: [0.0, 0.01 * (k % 2) as f64, -0.005],
                    modules: vec![ModuleSample {
                        label: "ys".into(),
                        x_m: if k < 25 { 0.0 } else { -(k - 25) as f64 * 1e-3 },
                        y_m: if k < 25 { -(k as f64) * 1e-3 } else { -0.025 },
                        psi_rad: 0.0,
                        theta_a_rad: 0.0,
                        state: u8::from((20..30).contains(&k)),
                        extension_m: 0.0,
                        in_water: false,
                        b_body_t: [0.0; 3],
                        b_t: [0.0; 3],
                    }],
                    wall_width_m: None,
                    cylinder_m: None,
                }
            })
            .collect()
    }

    #[test]
    fn svg_holds_both_state_colours_and_all_three_axes() {
        let dir = std::env::temp_dir().join(format!("helmsman-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = samples();
        let path = dir.join("path.svg");
        trajectory_svg(&path, &s).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        assert!(
            svg.contains("#1F77B4") && svg.contains("#D62728"),
            "state colours"
        );
        let fields = dir.join("fields.svg");
        fields_svg(&fields, &s).unwrap();
        let svg = std::fs::read_to_string(&fields).unwrap();
        for name in ["Bx", "By", "Bz"] {
            assert!(svg.contains(name), "{name}");
        }
        let png = dir.join("path.png");
        trajectory_png(&png, &s).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        fields_png(&dir.join("fields.png"), &s).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn nothing_to_plot_is_an_error() {
        let dir = std::env::temp_dir();
        assert!(matches!(
            trajectory_svg(&dir.join("helmsman-empty.svg"), &[]),
            Err(PlotError::Empty)
        ));
        let mut s = samples();
        s.iter_mut().for_each(|x| x.modules.clear());
        assert!(matches!(
            trajectory_svg(&dir.join("helmsman-none.svg"), &s),
            Err(PlotError::NoModule)
        ));
    }
}
