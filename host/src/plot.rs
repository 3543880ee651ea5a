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

/// One axis's extremes over a run of consecutive points: (t, value) of the
/// lowest and of the highest.
type Bucket = ((f64, f32), (f64, f32));

/// A field series reduced as it is built: for each axis, the lowest and the
/// highest point of each bucket of consecutive points, which keeps every
/// edge of a square wave visible. Up to [`MAX_POINTS`] points every point is
/// kept; past that, neighbouring buckets merge whenever there are more than
/// `MAX_POINTS / 2`, so the memory stays bounded however long the series (a
/// preview of hours of ticks).
#[derive(Debug, Clone)]
pub struct Envelope {
    /// Points per bucket.
    width: usize,
    /// Points in the bucket being filled.
    filling: usize,
    /// The bucket being filled, per axis.
    current: [Option<Bucket>; 3],
    /// The buckets filled, per axis.
    done: [Vec<Bucket>; 3],
    /// The first and last times seen.
    span: Option<(f64, f64)>,
}

impl Default for Envelope {
    fn default() -> Self {
        Envelope::new()
    }
}

impl Envelope {
    /// An empty series.
    pub fn new() -> Envelope {
        Envelope {
            width: 1,
            filling: 0,
            current: [None; 3],
            done: Default::default(),
            span: None,
        }
    }

    /// Adds the next point (times in order).
    pub fn push(&mut self, (t, b): Point) {
        self.span = Some(self.span.map_or((t, t), |(t0, _)| (t0, t)));
        for (axis, c) in self.current.iter_mut().enumerate() {
            let v = b[axis];
            *c = Some(match *c {
                None => ((t, v), (t, v)),
                Some((lo, hi)) => (
                    if v < lo.1 { (t, v) } else { lo },
                    if v > hi.1 { (t, v) } else { hi },
                ),
            });
        }
        self.filling += 1;
        if self.filling == self.width {
            self.close_bucket();
            // One point per bucket up to MAX_POINTS of them; two (the
            // extremes) per wider bucket, so half as many.
            let most = if self.width == 1 {
                MAX_POINTS
            } else {
                MAX_POINTS / 2
            };
            if self.done[0].len() > most {
                for d in &mut self.done {
                    *d = d
                        .chunks(2)
                        .map(|pair| {
                            pair.iter()
                                .copied()
                                .reduce(|a, b| {
                                    (
                                        if b.0 .1 < a.0 .1 { b.0 } else { a.0 },
                                        if b.1 .1 > a.1 .1 { b.1 } else { a.1 },
                                    )
                                })
                                .expect("chunks are not empty")
                        })
                        .collect();
                }
                self.width *= 2;
            }
        }
    }

    fn close_bucket(&mut self) {
        for (d, c) in self.done.iter_mut().zip(&mut self.current) {
            d.extend(c.take());
        }
        self.filling = 0;
    }

    /// Whether no point was added.
    pub fn is_empty(&self) -> bool {
        self.span.is_none()
    }

    /// The first and last times.
    fn times(&self) -> (f64, f64) {
        self.span.unwrap_or((0.0, 1.0))
    }

    /// Axis `axis` as a line: each bucket's two extremes in time order.
    fn series(&self, axis: usize) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(2 * self.done[axis].len() + 2);
        for &(lo, hi) in self.done[axis].iter().chain(&self.current[axis]) {
            let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
            out.push((a.0, a.1 as f64));
            if b.0 != a.0 {
                out.push((b.0, b.1 as f64));
            }
        }
        out
    }
}

impl FromIterator<Point> for Envelope {
    fn from_iter<I: IntoIterator<Item = Point>>(points: I) -> Envelope {
        let mut e = Envelope::new();
        for p in points {
            e.push(p);
        }
        e
    }
}

/// Where a segment starts on a plot, and its label.
#[derive(Debug, Clone, PartialEq)]
pub struct Boundary {
    /// Seconds from the program's start.
    pub t_s: f64,
    /// The segment's label (or its block's name), if any.
    pub label: Option<String>,
}

/// The segment boundaries of `program`, at the times its segments start
/// (each play of a repeated segment is one segment here; only the first
/// is marked). A boundary between two segments of the same label is kept
/// but unlabelled, so a block played many times is named once per play of
/// the block, not once per segment.
pub fn boundaries(program: &crate::gait::Program) -> Vec<Boundary> {
    let mut out = Vec::with_capacity(program.segments.len());
    let mut t = 0.0;
    let mut previous: Option<&Option<String>> = None;
    for (s, src) in program.segments.iter().zip(&program.sources) {
        let label = match previous {
            Some(p) if *p == src.label => None,
            _ => src.label.clone(),
        };
        out.push(Boundary { t_s: t, label });
        previous = Some(&src.label);
        t += s.duration_us as f64 * s.repeat as f64 / 1e6;
    }
    out
}

/// The legend entry of the field the measured currents make.
pub const MEASURED_LABEL: &str = "measured (I × k)";

/// The field at the centre that the coil currents `current_a` make, with
/// the coil constants `mt_per_a` (`Info::field_per_current_mt_per_a`), mT
/// per axis: `I × k`. From sensed currents it is the measured field as far
/// as the coil constants are right; it is not a magnetometer's reading.
pub fn field_of_currents(current_a: [f32; 3], mt_per_a: [f32; 3]) -> [f32; 3] {
    [
        current_a[0] * mt_per_a[0],
        current_a[1] * mt_per_a[1],
        current_a[2] * mt_per_a[2],
    ]
}

/// What a plot shows besides the field setpoints.
#[derive(Debug, Clone, Default)]
pub struct Extras<'a> {
    /// Segment boundaries, drawn as vertical lines with their labels.
    pub boundaries: &'a [Boundary],
    /// Coil currents per axis (A), drawn in a panel of their own.
    pub currents: Option<&'a Envelope>,
    /// The currents are the setpoint's, not measured (a device without
    /// current sensing): the currents' legend says so, so that nobody
    /// reads them as a measurement.
    pub currents_commanded: bool,
    /// The field the measured currents make, per axis (mT, see
    /// [`field_of_currents`]), drawn solid under each axis's setpoint,
    /// which is then dashed, with a legend ([`MEASURED_LABEL`]).
    pub measured: Option<&'a Envelope>,
    /// One field scale per axis instead of one shared by the three.
    pub own_scales: bool,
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
    let envelope: Envelope = points.iter().copied().collect();
    fields_with(path, title, &envelope, limits_mt, &Extras::default())
}

/// [`fields`] of a series already reduced as it was built (see
/// [`Envelope`]).
pub fn fields_of(
    path: &Path,
    title: &str,
    points: &Envelope,
    limits_mt: [f32; 3],
) -> Result<(), PlotError> {
    fields_with(path, title, points, limits_mt, &Extras::default())
}

/// [`fields_of`] with segment boundaries, currents and the choice of
/// scales in `extras`.
///
/// By default the three field panels share one scale, the largest |B| of
/// any axis (so that a panel's height compares with another's); each
/// axis's limit is a dashed line labelled with its value where it falls
/// within that scale.
pub fn fields_with(
    path: &Path,
    title: &str,
    points: &Envelope,
    limits_mt: [f32; 3],
    extras: &Extras<'_>,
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
                draw(&root, title, points, limits_mt, extras).map_err(draw_err)?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            svg.into_bytes()
        }
        Format::Png => {
            let mut rgb = vec![0u8; (w * h * 3) as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                draw(&root, title, points, limits_mt, extras).map_err(draw_err)?;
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

/// The half-height of a field panel: 10 % above the largest |value|, at
/// least 1.
fn scale(peak: f64) -> f64 {
    peak.max(1.0) * 1.1
}

/// The half-heights of the three field panels for the axes' largest |B|
/// `peaks`: one shared by all, the largest, unless `own`.
fn spans(peaks: [f64; 3], own: bool) -> [f64; 3] {
    let shared = scale(peaks.iter().copied().fold(0.0, f64::max));
    peaks.map(|p| if own { scale(p) } else { shared })
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    points: &Envelope,
    limits_mt: [f32; 3],
    extras: &Extras<'_>,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(e)?;
    let panels = root.split_evenly((3 + usize::from(extras.currents.is_some()), 1));
    let (t0, t1) = points.times();
    let t1 = t1.max(t0 + 1e-3);
    let colours = [
        RGBColor(200, 40, 40),
        RGBColor(30, 130, 40),
        RGBColor(40, 70, 200),
    ];
    let series: Vec<Vec<(f64, f64)>> = (0..3).map(|a| points.series(a)).collect();
    let measured: Option<Vec<Vec<(f64, f64)>>> = extras
        .measured
        .map(|m| (0..3).map(|a| m.series(a)).collect());
    // The scale holds the measured field too: an overshoot must not be
    // drawn off the panel.
    let peaks: Vec<f64> = (0..3)
        .map(|a| {
            series[a]
                .iter()
                .chain(measured.iter().flat_map(|m| &m[a]))
                .fold(0.0f64, |m, p| m.max(p.1.abs()))
        })
        .collect();
    let spans = spans([peaks[0], peaks[1], peaks[2]], extras.own_scales);
    let label_font = ("sans-serif", 13).into_font().color(&BLACK.mix(0.7));
    for (axis, panel) in panels.iter().take(3).enumerate() {
        let limit = limits_mt[axis] as f64;
        let span = spans[axis];
        let mut chart = ChartBuilder::on(panel)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, -span..span)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(if axis == 2 && extras.currents.is_none() {
                "t (s)"
            } else {
                ""
            })
            .y_desc(if measured.is_some() {
                format!("B{} (mT)", ["x", "y", "z"][axis])
            } else {
                format!("B{} setpoint (mT)", ["x", "y", "z"][axis])
            })
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e)?;
        draw_boundaries(
            &mut chart,
            extras.boundaries,
            (t0, t1),
            -span..span,
            axis == 0,
        )?;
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
            // The label just inside the upper line, at the right.
            let (x, y) = area_coord(&chart, (t1, limit));
            chart
                .plotting_area()
                .strip_coord_spec()
                .draw(&Text::new(
                    format!("limit ±{limit} mT"),
                    (x - 110, y + 3),
                    label_font.clone(),
                ))
                .map_err(e)?;
        }
        let colour = colours[axis];
        match &measured {
            None => {
                chart
                    .draw_series(LineSeries::new(
                        series[axis].iter().copied(),
                        colour.stroke_width(2),
                    ))
                    .map_err(e)?;
            }
            Some(m) => {
                // The measured field solid and lighter, the setpoint dashed
                // and thin on top of it, so both show where they agree.
                let light = colour.mix(0.45);
                chart
                    .draw_series(LineSeries::new(
                        m[axis].iter().copied(),
                        light.stroke_width(3),
                    ))
                    .map_err(e)?
                    .label(MEASURED_LABEL)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], light.stroke_width(3))
                    });
                chart
                    .draw_series(DashedLineSeries::new(
                        series[axis].iter().copied(),
                        5,
                        3,
                        colour.stroke_width(1),
                    ))
                    .map_err(e)?
                    .label("setpoint")
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(1))
                    });
                draw_legend(&mut chart)?;
            }
        }
    }
    if let (Some(currents), Some(panel)) = (extras.currents, panels.get(3)) {
        let lines: Vec<Vec<(f64, f64)>> = (0..3).map(|a| currents.series(a)).collect();
        let peak = lines.iter().flatten().fold(0.0f64, |m, p| m.max(p.1.abs()));
        let span = peak.max(0.1) * 1.1;
        let mut chart = ChartBuilder::on(panel)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, -span..span)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("coil current (A)")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e)?;
        draw_boundaries(&mut chart, extras.boundaries, (t0, t1), -span..span, false)?;
        for (axis, line) in lines.into_iter().enumerate() {
            chart
                .draw_series(LineSeries::new(line, colours[axis].stroke_width(2)))
                .map_err(e)?
                .label(if extras.currents_commanded {
                    format!("I{} (setpoint current, not sensed)", ["x", "y", "z"][axis])
                } else {
                    format!("I{}", ["x", "y", "z"][axis])
                })
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], colours[axis].stroke_width(2))
                });
        }
        draw_legend(&mut chart)?;
    }
    Ok(())
}

/// The legend box of a panel, in its upper right corner.
fn draw_legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(|e| e.to_string())
}

/// The chart's type: time in s against a value, both `f64`.
type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The pixel of `point` within the chart's plotting area (whose own
/// drawing, without coordinates, counts from its top left corner).
fn area_coord<DB: DrawingBackend>(chart: &Chart<'_, DB>, point: (f64, f64)) -> (i32, i32) {
    let (x, y) = chart.backend_coord(&point);
    let (x0, y0) = chart.plotting_area().get_base_pixel();
    (x - x0, y - y0)
}

/// Draws the segment boundaries within `times` as thin vertical lines and,
/// when `labelled`, their labels along the top.
fn draw_boundaries<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    marks: &[Boundary],
    (t0, t1): (f64, f64),
    values: std::ops::Range<f64>,
    labelled: bool,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let font = ("sans-serif", 12).into_font().color(&BLACK.mix(0.75));
    // Two rows of labels: one that would run into the label before it in
    // the first row goes to the second, and is left out only if both are
    // taken there.
    let mut free_from = [i32::MIN; 2];
    for b in marks.iter().filter(|b| b.t_s > t0 && b.t_s < t1) {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(b.t_s, values.start), (b.t_s, values.end)],
                BLACK.mix(0.25).stroke_width(1),
            )))
            .map_err(e)?;
    }
    if !labelled {
        return Ok(());
    }
    for b in marks.iter().filter(|b| b.t_s >= t0 && b.t_s < t1) {
        let Some(label) = &b.label else { continue };
        let (x, y) = area_coord(chart, (b.t_s, values.end));
        // About 7 px a character at this size.
        let width = 7 * label.chars().count() as i32;
        let Some(row) = (0..2).find(|&r| x >= free_from[r]) else {
            continue;
        };
        chart
            .plotting_area()
            .strip_coord_spec()
            .draw(&Text::new(
                label.clone(),
                (x + 3, y + 2 + 15 * row as i32),
                font.clone(),
            ))
            .map_err(e)?;
        free_from[row] = x + width + 10;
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
        let e: Envelope = points.iter().copied().collect();
        let e = e.series(0);
        assert!(e.len() <= MAX_POINTS + 4, "{}", e.len());
        assert!(e.iter().any(|p| p.1 == 10.0) && e.iter().any(|p| p.1 == -10.0));
        assert!(e.windows(2).all(|w| w[0].0 <= w[1].0));
        // Every edge of the square wave is kept.
        let edges = e.windows(2).filter(|w| w[0].1 != w[1].1).count();
        assert_eq!(edges, 99);
    }

    #[test]
    fn the_axes_share_one_scale_unless_asked() {
        assert_eq!(spans([5.0, 24.0, 0.0], false), [24.0 * 1.1; 3]);
        assert_eq!(spans([5.0, 24.0, 0.0], true), [5.0 * 1.1, 24.0 * 1.1, 1.1]);
    }

    #[test]
    fn boundaries_are_labelled_once_per_run_of_a_label() {
        let p = crate::gait::parse_str(
            "[[step]]\nlabel = \"a\"\nduration = \"1 s\"\nrepeat = 2\n[[step]]\nlabel = \"a\"\nduration = \"0.5 s\"\n\
             [[step]]\nlabel = \"b\"\nduration = \"1 s\"\n[[step]]\nduration = \"1 s\"\n",
            "t",
        )
        .unwrap();
        let b = boundaries(&p);
        let shown: Vec<(f64, Option<&str>)> =
            b.iter().map(|b| (b.t_s, b.label.as_deref())).collect();
        assert_eq!(
            shown,
            [(0.0, Some("a")), (2.0, None), (2.5, Some("b")), (3.5, None)]
        );
    }

    #[test]
    fn a_plot_labels_its_limits_segments_and_currents() {
        let p = crate::gait::parse_str(
            "[[step]]\nlabel = \"ramp\"\nduration = \"0.75 s\"\ny = { from = \"0 mT\", to = \"24 mT\" }\n\
             [[step]]\nlabel = \"off\"\nduration = \"0.5 s\"\n",
            "t",
        )
        .unwrap();
        let rows = crate::preview::preview(&p, crate::preview::config(None), Some(1000.0)).unwrap();
        let fields: Envelope = rows.iter().map(|r| (r.t_s, r.setpoint_mt)).collect();
        let currents: Envelope = rows
            .iter()
            .map(|r| (r.t_s, r.setpoint_mt.map(|b| b / 2.0)))
            .collect();
        let marks = boundaries(&p);
        let dir = std::env::temp_dir().join(format!("helmsman-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.svg");
        let extras = Extras {
            boundaries: &marks,
            currents: Some(&currents),
            own_scales: false,
            ..Extras::default()
        };
        fields_with(&path, "t", &fields, [30.0, 25.0, 15.0], &extras).unwrap();
        let svg = std::fs::read_to_string(&path).unwrap();
        // The shared scale is 26.4 mT: y's and z's limits are within it,
        // x's is not.
        assert!(svg.contains("limit ±25 mT") && svg.contains("limit ±15 mT"));
        assert!(!svg.contains("limit ±30 mT"));
        assert!(svg.contains(">\nramp\n</text>") && svg.contains(">\noff\n</text>"));
        assert!(svg.contains("coil current (A)"));
        // The 0.75 s boundary, on each of the four panels.
        assert!(
            svg.matches("<polyline").count() >= 4 + 4 + 6,
            "{}",
            svg.matches("<polyline").count()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_measured_field_is_drawn_with_its_legend_only_when_given() {
        let rows: Vec<(f64, [f32; 3])> = (0..200)
            .map(|i| (i as f64 * 0.01, [10.0, -5.0, 0.0]))
            .collect();
        let k = [2.0, 1.25, 0.5];
        let fields: Envelope = rows.iter().copied().collect();
        let currents: Envelope = rows
            .iter()
            .map(|&(t, b)| (t, [b[0] / k[0], b[1] / k[1], b[2] / k[2]]))
            .collect();
        let measured: Envelope = rows
            .iter()
            .map(|&(t, b)| (t, field_of_currents([b[0] / k[0], b[1] / k[1], 0.0], k)))
            .collect();
        let dir = std::env::temp_dir().join(format!("helmsman-plot-m-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.svg");
        let draw = |extras: &Extras<'_>| {
            fields_with(&path, "t", &fields, [30.0, 25.0, 15.0], extras).unwrap();
            std::fs::read_to_string(&path).unwrap()
        };
        let with = draw(&Extras {
            currents: Some(&currents),
            measured: Some(&measured),
            ..Extras::default()
        });
        // One legend per field panel.
        assert_eq!(with.matches(MEASURED_LABEL).count(), 3, "{with}");
        assert_eq!(with.matches(">\nsetpoint\n</text>").count(), 3);
        let without = draw(&Extras {
            currents: Some(&currents),
            currents_commanded: true,
            ..Extras::default()
        });
        assert!(!without.contains(MEASURED_LABEL));
        assert!(without.contains("Ix (setpoint current, not sensed)"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_field_of_currents_is_current_times_constant_per_axis() {
        assert_eq!(
            field_of_currents([5.0, -2.0, 0.5], [2.0, 1.5, 4.0]),
            [10.0, -3.0, 2.0]
        );
    }

    #[test]
    fn short_series_are_drawn_point_for_point() {
        let points: Vec<Point> = (0..MAX_POINTS)
            .map(|i| (i as f64, [i as f32, -(i as f32), 0.0]))
            .collect();
        let e: Envelope = points.iter().copied().collect();
        let x = e.series(0);
        assert_eq!(x.len(), MAX_POINTS);
        assert!(x
            .iter()
            .zip(&points)
            .all(|(a, p)| a.0 == p.0 && a.1 == p.1[0] as f64));
    }
}
