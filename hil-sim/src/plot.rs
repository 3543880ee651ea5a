//! Plots of a run, as PNG or SVG (plotters): one picture per point a scene
//! makes ([`Plot`]), drawn from the recorded samples and the [`Scenery`]
//! the world adds to them.
//!
//! | plot | drawn when | shows |
//! |---|---|---|
//! | `trajectory` | a module | the path, equal axes, coloured by time; start, corner, end, switches |
//! | `switching` | a module switched | tilt against the field along each unit's switching axis: the hysteresis |
//! | `states` | two modules | each module's state over time, the global code \[ij\] |
//! | `heading` | a module turned 45° or more | heading and state over time |
//! | `swim` | water | position across the water's edge, along it, state and immersion |
//! | `push` | a cylinder | robot and cylinder along the push, over time |
//! | `stent` | a wall | channel width and robot position over time |
//!
//! The same drawing code serves both formats; the file's format is chosen by
//! the function called, not by its extension.

use std::ops::Range;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::robot::world::Sample;

/// Size of a single-panel plot, pixels.
pub const SIZE: (u32, u32) = (900, 700);

/// Colour of State \[0\].
const CLOSED: RGBColor = RGBColor(31, 119, 180);
/// Colour of State \[1\].
const OPEN: RGBColor = RGBColor(214, 39, 40);
/// Colours of Bx, By, Bz.
const AXES: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
];
/// Colours of further series (modules, objects).
const SERIES: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];
/// Reference lines (thresholds, edges).
const REFERENCE: RGBColor = RGBColor(110, 110, 110);
/// Water, and the channel, shaded.
const WATER: RGBColor = RGBColor(200, 225, 245);
/// Top of the tilt axis of the switching plot, deg: above the 90° stop,
/// so that the legend has a row of its own.
const TILT_TOP: f64 = 118.0;
/// Font of captions and of text in the plots.
const FONT: &str = "sans-serif";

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
    /// The samples lack what this plot shows (no switch, no water, ...).
    #[error("nothing for the {0} plot in these samples")]
    NotApplicable(&'static str),
    /// The backend failed (file, font or encoding).
    #[error("plot backend: {0}")]
    Backend(String),
}

fn backend<E: std::error::Error>(e: E) -> PlotError {
    PlotError::Backend(e.to_string())
}

/// One module as the plots need it beyond its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct ModuleInfo {
    /// The module's label.
    pub label: String,
    /// Unit vector in the body frame (X, Y) along which a field switches the
    /// unit from State \[0\] to \[1\]: its net moment in State \[1\].
    pub axis: [f64; 2],
    /// The model's slow-ramp thresholds along `axis` (mT): forward (a
    /// positive field) and back (the magnitude of a negative one).
    pub thresholds_mt: Option<[f64; 2]>,
}

/// A change of state of one module.
#[derive(Debug, Clone, PartialEq)]
pub struct Switch {
    /// When it happened, s (the world's time, as the samples').
    pub t_s: f64,
    /// Index of the module.
    pub module: usize,
    /// State before (0 or 1).
    pub from: u8,
    /// State after.
    pub to: u8,
    /// Field at the module in its body frame at that instant, mT.
    pub b_body_mt: [f64; 3],
    /// Its component along the module's switching axis, mT: the switching
    /// field.
    pub b_axis_mt: f64,
}

/// What the world adds to the samples for the plots: the modules' switching
/// axes, the water and the channel, and every switch.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scenery {
    /// Every module, in the samples' order.
    pub modules: Vec<ModuleInfo>,
    /// The water region, `[[x0, x1], [y0, y1]]` (mm, global), if any.
    pub water_mm: Option<[[f64; 2]; 2]>,
    /// The channel's global y range (mm), if there is a wall.
    pub channel_mm: Option<[f64; 2]>,
    /// The channel's unloaded width (mm), if there is a wall.
    pub wall_rest_mm: Option<f64>,
    /// Every switch of every module, in time order.
    pub switches: Vec<Switch>,
}

/// "body +Y" for a switching axis along body Y, and so on.
pub fn axis_name(axis: [f64; 2]) -> String {
    let name = |c: &str, v: f64| format!("body {}{c}", if v < 0.0 { "-" } else { "+" });
    if axis[1].abs() > 0.999 {
        name("Y", axis[1])
    } else if axis[0].abs() > 0.999 {
        name("X", axis[0])
    } else {
        format!("body ({:.2}, {:.2})", axis[0], axis[1])
    }
}

/// The pictures [`draw`] can make.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plot {
    /// The path of every module, equal axes, coloured by time.
    Trajectory,
    /// Tilt angle against the field along each unit's switching axis.
    Switching,
    /// The state of each module over time with the global code \[ij\].
    States,
    /// Heading and state over time.
    Heading,
    /// Position across and along the water's edge, state, immersion.
    Swim,
    /// Robot and cylinder along the push over time.
    Push,
    /// Channel width and robot position over time.
    Stent,
}

impl Plot {
    /// Every plot, in the order a run writes them.
    pub const ALL: [Plot; 7] = [
        Plot::Trajectory,
        Plot::Switching,
        Plot::States,
        Plot::Heading,
        Plot::Swim,
        Plot::Push,
        Plot::Stent,
    ];

    /// The file name without extension.
    pub fn name(self) -> &'static str {
        match self {
            Plot::Trajectory => "trajectory",
            Plot::Switching => "switching",
            Plot::States => "states",
            Plot::Heading => "heading",
            Plot::Swim => "swim",
            Plot::Push => "push",
            Plot::Stent => "stent",
        }
    }

    /// Whether these samples hold what the plot shows.
    pub fn applies(self, samples: &[Sample], scenery: &Scenery) -> bool {
        let Some(first) = samples.first() else {
            return false;
        };
        let n = first.modules.len();
        if n == 0 {
            return false;
        }
        match self {
            Plot::Trajectory => true,
            Plot::Switching => !scenery.switches.is_empty(),
            Plot::States => n >= 2,
            Plot::Heading => (0..n).any(|i| {
                let (lo, hi) = min_max(
                    samples
                        .iter()
                        .filter_map(|s| s.modules.get(i))
                        .map(|m| m.psi_rad),
                );
                (hi - lo).to_degrees() >= 45.0
            }),
            Plot::Swim => scenery.water_mm.is_some(),
            Plot::Push => samples.iter().any(|s| s.cylinder_m.is_some()),
            Plot::Stent => samples.iter().any(|s| s.wall_width_m.is_some()),
        }
    }

    /// Its size in pixels for samples with `modules` modules.
    pub fn size(self, modules: usize) -> (u32, u32) {
        match self {
            Plot::Trajectory => (1090, 750),
            Plot::Switching => (560 * modules.clamp(1, 2) as u32, 560),
            _ => SIZE,
        }
    }
}

/// Draws `plot` as a PNG file.
pub fn png(
    plot: Plot,
    path: &Path,
    samples: &[Sample],
    scenery: &Scenery,
) -> Result<(), PlotError> {
    let n = samples.first().map_or(0, |s| s.modules.len());
    let root = BitMapBackend::new(path, plot.size(n)).into_drawing_area();
    draw(plot, &root, samples, scenery)?;
    root.present().map_err(backend)
}

/// Draws `plot` as an SVG file.
pub fn svg(
    plot: Plot,
    path: &Path,
    samples: &[Sample],
    scenery: &Scenery,
) -> Result<(), PlotError> {
    let n = samples.first().map_or(0, |s| s.modules.len());
    let root = SVGBackend::new(path, plot.size(n)).into_drawing_area();
    draw(plot, &root, samples, scenery)?;
    root.present().map_err(backend)
}

/// Draws `plot` onto any plotters drawing area.
pub fn draw<DB: DrawingBackend>(
    plot: Plot,
    root: &DrawingArea<DB, Shift>,
    samples: &[Sample],
    scenery: &Scenery,
) -> Result<(), PlotError> {
    let first = samples.first().ok_or(PlotError::Empty)?;
    if first.modules.is_empty() {
        return Err(PlotError::NoModule);
    }
    if !plot.applies(samples, scenery) {
        return Err(PlotError::NotApplicable(plot.name()));
    }
    root.fill(&WHITE).map_err(backend)?;
    match plot {
        Plot::Trajectory => draw_trajectory(root, samples, scenery),
        Plot::Switching => draw_switching(root, samples, scenery),
        Plot::States => draw_states(root, samples, scenery),
        Plot::Heading => draw_heading(root, samples, scenery),
        Plot::Swim => draw_swim(root, samples, scenery),
        Plot::Push => draw_push(root, samples, scenery),
        Plot::Stent => draw_stent(root, samples, scenery),
    }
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

/// Smallest and largest of some values (`(MAX, MIN)` when there are none).
fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// A range around `lo..hi` with a margin, never empty (at least `least`).
fn padded_by(lo: f64, hi: f64, least: f64) -> Range<f64> {
    let span = (hi - lo).max(least);
    let mid = 0.5 * (lo + hi);
    (mid - 0.58 * span)..(mid + 0.58 * span)
}

/// A range around `lo..hi` with a margin, at least 1 wide.
fn padded(lo: f64, hi: f64) -> Range<f64> {
    padded_by(lo, hi, 1.0)
}

/// The samples' time range.
fn time_range(samples: &[Sample]) -> Range<f64> {
    let t0 = samples.first().map_or(0.0, |s| s.t_s);
    let t1 = samples.last().map_or(1.0, |s| s.t_s);
    t0..(if t1 > t0 { t1 } else { t0 + 1.0 })
}

/// The switch markers' colour: to State \[1\] red, to \[0\] blue.
fn switch_colour(to: u8) -> RGBColor {
    if to == 1 {
        OPEN
    } else {
        CLOSED
    }
}

/// A line of a time-series panel.
struct Line {
    name: String,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
    /// Dashed (a reference: threshold, edge), else solid.
    dashed: bool,
}

impl Line {
    fn solid(name: impl Into<String>, colour: RGBColor, points: Vec<(f64, f64)>) -> Line {
        Line {
            name: name.into(),
            colour,
            points,
            dashed: false,
        }
    }

    /// A horizontal reference line at `y` over `t`.
    fn level(name: impl Into<String>, y: f64, t: &Range<f64>) -> Line {
        Line {
            name: name.into(),
            colour: REFERENCE,
            points: vec![(t.start, y), (t.end, y)],
            dashed: true,
        }
    }
}

/// One panel of lines against time, with vertical marks at the switches.
fn series_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    y_desc: &str,
    t: &Range<f64>,
    lines: &[Line],
    switches: &[Switch],
) -> Result<(), PlotError> {
    let (lo, hi) = min_max(lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)));
    // Room above the data for the legend: its rows (about 19 px each and
    // a border) as a fraction of the plotting area's height (the panel less
    // its caption, label area and margins).
    let span = (hi - lo).max(1.0);
    let rows = (lines.len() + usize::from(!switches.is_empty())) as f64;
    let plot_h = (f64::from(area.dim_in_pixel().1) - 85.0).max(40.0);
    let f = ((19.0 * rows + 18.0) / plot_h).min(0.6);
    let data = 1.13 * span;
    let y = (lo - 0.08 * span)..(hi + 0.05 * span + data * f / (1.0 - f));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(65)
        .build_cartesian_2d(t.clone(), y)
        .map_err(backend)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .label_style((FONT, 14))
        .draw()
        .map_err(backend)?;
    let y = chart.y_range();
    for (k, s) in switches.iter().enumerate() {
        let c = switch_colour(s.to);
        let anno = chart
            .draw_series(DashedLineSeries::new(
                [(s.t_s, y.start), (s.t_s, y.end)],
                4,
                4,
                c.mix(0.6).stroke_width(1),
            ))
            .map_err(backend)?;
        if k == 0 {
            anno.label("switch (red: to [1], blue: to [0])")
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(1)));
        }
    }
    for l in lines {
        let c = l.colour;
        let anno = if l.dashed {
            chart
                .draw_series(DashedLineSeries::new(
                    l.points.iter().copied(),
                    8,
                    5,
                    c.stroke_width(2),
                ))
                .map_err(backend)?
        } else {
            chart
                .draw_series(LineSeries::new(l.points.iter().copied(), c.stroke_width(2)))
                .map_err(backend)?
        };
        anno.label(l.name.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()
        .map_err(backend)?;
    Ok(())
}

/// A 0/1 trace drawn as steps: `(t, value)` at each sample.
fn steps(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (t, v) in points {
        if let Some(&(_, last)) = out.last() {
            if last != v {
                out.push((t, last));
            }
        }
        out.push((t, v));
    }
    out
}

/// A panel of 0/1 lanes against time (the first lane on top, each named by
/// a label written above it that says what high means), optionally
/// with the code the lanes spell (`[ij]`, lane 0 first) written over each
/// interval where it is constant.
fn lanes_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    t: &Range<f64>,
    lanes: &[(String, Vec<(f64, u8)>)],
    codes: bool,
) -> Result<(), PlotError> {
    const PITCH: f64 = 1.6;
    let n = lanes.len();
    let top = n as f64 * PITCH + if codes { 0.9 } else { 0.0 };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(65)
        .build_cartesian_2d(t.clone(), -0.4..top)
        .map_err(backend)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .disable_y_mesh()
        .y_labels(0)
        .label_style((FONT, 14))
        .draw()
        .map_err(backend)?;
    let base = |k: usize| (n - 1 - k) as f64 * PITCH;
    for (k, (name, trace)) in lanes.iter().enumerate() {
        let c = SERIES[k % SERIES.len()];
        let b = base(k);
        let pts = steps(trace.iter().map(|&(t, v)| (t, b + f64::from(v))));
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(3)))
            .map_err(backend)?;
        let span = t.end - t.start;
        chart
            .draw_series([Text::new(
                name.clone(),
                (t.start + 0.01 * span, b + 1.3),
                TextStyle::from((FONT, 15).into_font())
                    .color(&c)
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            )])
            .map_err(backend)?;
    }
    if codes && n > 0 {
        // Intervals of a constant code, from every lane's value at each
        // sample (the lanes share their sample times).
        let len = lanes.iter().map(|l| l.1.len()).min().unwrap_or(0);
        let code =
            |j: usize| -> String { lanes.iter().map(|l| char::from(b'0' + l.1[j].1)).collect() };
        let mut start = 0;
        for j in 1..=len {
            if j == len || code(j) != code(start) {
                let (a, b) = (lanes[0].1[start].0, lanes[0].1[j - 1].0);
                if j < len {
                    let tj = lanes[0].1[j].0;
                    chart
                        .draw_series(DashedLineSeries::new(
                            [(tj, -0.4), (tj, top)],
                            4,
                            4,
                            REFERENCE.stroke_width(1),
                        ))
                        .map_err(backend)?;
                }
                if b - a > 0.02 * (t.end - t.start) {
                    chart
                        .draw_series([Text::new(
                            format!("[{}]", code(start)),
                            (0.5 * (a + b), top - 0.15),
                            TextStyle::from((FONT, 22).into_font())
                                .pos(Pos::new(HPos::Center, VPos::Top)),
                        )])
                        .map_err(backend)?;
                }
                start = j;
            }
        }
    }
    Ok(())
}

/// Each module's state over time, as lanes.
fn state_lanes(samples: &[Sample], scenery: &Scenery) -> Vec<(String, Vec<(f64, u8)>)> {
    let n = samples[0].modules.len();
    (0..n)
        .map(|i| {
            let name = format!(
                "{}: high State [1], low State [0]",
                label_of(samples, scenery, i)
            );
            let trace = samples
                .iter()
                .filter_map(|s| s.modules.get(i).map(|m| (s.t_s, m.state)))
                .collect();
            (name, trace)
        })
        .collect()
}

/// Splits `root` into a top panel of `fraction` of its height and the rest.
fn split<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fraction: f64,
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let h = root.dim_in_pixel().1;
    root.split_vertically((f64::from(h) * fraction) as u32)
}

/// The label of module `i`: the scenery's, else the samples'.
fn label_of(samples: &[Sample], scenery: &Scenery, i: usize) -> String {
    scenery.modules.get(i).map_or_else(
        || {
            samples[0]
                .modules
                .get(i)
                .map_or_else(String::new, |m| m.label.clone())
        },
        |m| m.label.clone(),
    )
}

/// A marker of the trajectory's legend.
#[derive(Clone, Copy)]
enum Marker {
    Start,
    Corner,
    End,
    Switch(u8),
    Region,
}

/// `marker` centred at pixel `(x, y)` of `area`.
fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    marker: Marker,
    (x, y): (i32, i32),
) -> Result<(), PlotError> {
    match marker {
        Marker::Start => area.draw(&Circle::new((x, y), 7, BLACK.filled())),
        Marker::Corner => area.draw(&Rectangle::new(
            [(x - 7, y - 7), (x + 7, y + 7)],
            BLACK.stroke_width(3),
        )),
        Marker::End => area.draw(&Circle::new((x, y), 7, BLACK.stroke_width(3))),
        Marker::Switch(to) => {
            area.draw(&TriangleMarker::new((x, y), 9, switch_colour(to).filled()))
        }
        Marker::Region => area.draw(&Rectangle::new(
            [(x - 10, y - 7), (x + 10, y + 7)],
            WATER.filled(),
        )),
    }
    .map_err(backend)
}

/// The paths, equal scales on both axes, coloured by time, with a colour
/// bar; start, corner (where a module has turned half its total turn, when
/// that is 45° or more), end and switches marked and named in a legend
/// beside the plot; water and the channel shaded.
fn draw_trajectory<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    samples: &[Sample],
    scenery: &Scenery,
) -> Result<(), PlotError> {
    let n = samples[0].modules.len();
    let t = time_range(samples);
    let pts = |i: usize| {
        samples
            .iter()
            .filter_map(move |s| s.modules.get(i).map(|m| (s.t_s, m.x_m * 1e3, m.y_m * 1e3)))
    };
    let (x0, x1) = min_max((0..n).flat_map(|i| pts(i).map(|p| p.1)));
    let (y0, y1) = min_max((0..n).flat_map(|i| pts(i).map(|p| p.2)));
    let (main, side) = root.split_horizontally(root.dim_in_pixel().0.saturating_sub(290));
    let (legend, bar) = side.split_vertically(side.dim_in_pixel().1 / 3);
    let build = |xr: Range<f64>, yr: Range<f64>| {
        ChartBuilder::on(&main)
            .caption("Path (colour: time)", (FONT, 22))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(xr, yr)
            .map_err(backend)
    };
    // Equal scales: the plotting area's size in pixels does not depend on
    // the ranges (the label areas are fixed), so measure it once.
    let (w, h) = build(0.0..1.0, 0.0..1.0)?.plotting_area().dim_in_pixel();
    main.fill(&WHITE).map_err(backend)?;
    let (xr, yr) = (padded(x0, x1), padded(y0, y1));
    let mm_per_px = ((xr.end - xr.start) / f64::from(w)).max((yr.end - yr.start) / f64::from(h));
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (hw, hh) = (
        0.5 * mm_per_px * f64::from(w),
        0.5 * mm_per_px * f64::from(h),
    );
    let (xr, yr) = ((cx - hw)..(cx + hw), (cy - hh)..(cy + hh));
    let mut chart = build(xr.clone(), yr.clone())?;
    chart
        .configure_mesh()
        .x_desc("global x (mm)")
        .y_desc("global y (mm)")
        .label_style((FONT, 14))
        .draw()
        .map_err(backend)?;
    let mut entries: Vec<(Marker, String)> = Vec::new();
    let clip = |r: &Range<f64>, a: f64, b: f64| (a.max(r.start), b.min(r.end));
    if let Some([wx, wy]) = scenery.water_mm {
        let (a, b) = clip(&xr, wx[0], wx[1]);
        let (c, d) = clip(&yr, wy[0], wy[1]);
        if a < b && c < d {
            chart
                .draw_series([Rectangle::new([(a, c), (b, d)], WATER.filled())])
                .map_err(backend)?;
            entries.push((Marker::Region, "water".into()));
        }
    }
    if let Some(ch) = scenery.channel_mm {
        let (c, d) = clip(&yr, ch[0], ch[1]);
        if c < d {
            chart
                .draw_series([Rectangle::new([(xr.start, c), (xr.end, d)], WATER.filled())])
                .map_err(backend)?;
            entries.push((
                Marker::Region,
                format!("channel, y {:.0} to {:.0} mm", ch[0], ch[1]),
            ));
        }
    }
    let colour = |time: f64| ViridisRGB::get_color_normalized(time, t.start, t.end);
    for i in 0..n {
        let p: Vec<_> = pts(i).collect();
        for w in p.windows(2) {
            chart
                .draw_series(LineSeries::new(
                    [(w[0].1, w[0].2), (w[1].1, w[1].2)],
                    colour(w[1].0).stroke_width(3),
                ))
                .map_err(backend)?;
        }
    }
    let at = |i: usize, time: f64| {
        pts(i)
            .min_by(|a, b| (a.0 - time).abs().total_cmp(&(b.0 - time).abs()))
            .map(|p| (p.1, p.2))
    };
    // Switches first, so that the start, corner and end stay visible.
    for to in [1u8, 0] {
        let marks: Vec<_> = scenery
            .switches
            .iter()
            .filter(|s| s.to == to)
            .filter_map(|s| at(s.module, s.t_s))
            .collect();
        if marks.is_empty() {
            continue;
        }
        let c = switch_colour(to);
        chart
            .draw_series(marks.iter().map(|&m| TriangleMarker::new(m, 9, c.filled())))
            .map_err(backend)?;
        entries.push((Marker::Switch(to), format!("switch to [{to}]")));
    }
    let mut starts = Vec::new();
    let mut ends = Vec::new();
    let mut corners = Vec::new();
    for i in 0..n {
        let p: Vec<_> = pts(i).collect();
        if let (Some(a), Some(b)) = (p.first(), p.last()) {
            starts.push((a.1, a.2));
            ends.push((b.1, b.2));
        }
        let psi: Vec<f64> = samples
            .iter()
            .filter_map(|s| s.modules.get(i).map(|m| m.psi_rad.to_degrees()))
            .collect();
        if let (Some(&p0), Some(&p1)) = (psi.first(), psi.last()) {
            let turn = p1 - p0;
            if turn.abs() >= 45.0 {
                if let Some(k) = psi.iter().position(|&v| (v - p0).abs() >= 0.5 * turn.abs()) {
                    corners.push(((p[k].1, p[k].2), turn, p[k].0));
                }
            }
        }
    }
    let px = mm_per_px;
    chart
        .draw_series(starts.iter().map(|&c| Circle::new(c, 7, BLACK.filled())))
        .map_err(backend)?;
    entries.push((Marker::Start, format!("start, {:.1} s", t.start)));
    chart
        .draw_series(corners.iter().map(|&(c, _, _)| {
            Rectangle::new(
                [
                    (c.0 - 7.0 * px, c.1 - 7.0 * px),
                    (c.0 + 7.0 * px, c.1 + 7.0 * px),
                ],
                BLACK.stroke_width(3),
            )
        }))
        .map_err(backend)?;
    if let Some(&(_, turn, at_s)) = corners.first() {
        entries.push((
            Marker::Corner,
            format!("corner: {turn:+.0} deg turn, {at_s:.1} s"),
        ));
    }
    chart
        .draw_series(
            ends.iter()
                .map(|&c| Circle::new(c, 7, BLACK.stroke_width(3))),
        )
        .map_err(backend)?;
    entries.push((Marker::End, format!("end, {:.1} s", t.end)));
    // The legend, beside the plot.
    legend
        .draw(&Text::new("Legend", (10, 25), (FONT, 18)))
        .map_err(backend)?;
    for (k, (m, label)) in entries.iter().enumerate() {
        let y = 55 + 26 * k as i32;
        draw_marker(&legend, *m, (22, y))?;
        legend
            .draw(&Text::new(
                label.as_str(),
                (42, y),
                TextStyle::from((FONT, 15).into_font()).pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(backend)?;
    }
    colour_bar(&bar, &t)
}

/// A vertical bar of the time colours.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    t: &Range<f64>,
) -> Result<(), PlotError> {
    let mut chart = ChartBuilder::on(area)
        .margin_top(10)
        .margin_bottom(55)
        .margin_right(150)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, t.clone())
        .map_err(backend)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .x_labels(0)
        .y_desc("time (s)")
        .label_style((FONT, 14))
        .draw()
        .map_err(backend)?;
    let k = 200;
    let dt = (t.end - t.start) / f64::from(k);
    chart
        .draw_series((0..k).map(|j| {
            let a = t.start + f64::from(j) * dt;
            Rectangle::new(
                [(0.0, a), (1.0, a + dt)],
                ViridisRGB::get_color_normalized(a + 0.5 * dt, t.start, t.end).filled(),
            )
        }))
        .map_err(backend)?;
    Ok(())
}

/// Tilt angle against the field along each unit's switching axis, one
/// panel per module: the branch taken is coloured by state, so the
/// hysteresis loop shows; the model's slow-ramp thresholds are dashed and
/// every switch is marked with the field it happened at.
fn draw_switching<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    samples: &[Sample],
    scenery: &Scenery,
) -> Result<(), PlotError> {
    let n = samples[0].modules.len();
    let panels = root.split_evenly((1, n.clamp(1, 2)));
    for (i, area) in panels.iter().enumerate().take(n) {
        let info = scenery.modules.get(i);
        let axis = info.map_or([0.0, 1.0], |m| m.axis);
        let label = label_of(samples, scenery, i);
        let pts: Vec<(f64, f64, u8)> = samples
            .iter()
            .filter_map(|s| s.modules.get(i))
            .map(|m| {
                let b = (m.b_body_t[0] * axis[0] + m.b_body_t[1] * axis[1]) * 1e3;
                (b, m.theta_a_rad.to_degrees(), m.state)
            })
            .collect();
        let thresholds = info.and_then(|m| m.thresholds_mt);
        let (mut lo, mut hi) = min_max(pts.iter().map(|p| p.0));
        if let Some([f, b]) = thresholds {
            lo = lo.min(-b);
            hi = hi.max(f);
        }
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{label}: tilt against the field"), (FONT, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            // Room above the open branch (at most 90 deg) for the legend.
            .build_cartesian_2d(padded_by(lo, hi, 10.0), -5.0..TILT_TOP)
            .map_err(backend)?;
        chart
            .configure_mesh()
            .x_desc(format!("field along {} (mT)", axis_name(axis)))
            .y_desc("tilt angle (deg)")
            .label_style((FONT, 14))
            .draw()
            .map_err(backend)?;
        if let Some([f, b]) = thresholds {
            chart
                .draw_series(DashedLineSeries::new(
                    [(f, -5.0), (f, 90.0)],
                    8,
                    5,
                    REFERENCE.stroke_width(2),
                ))
                .map_err(backend)?
                .label(format!("slow-ramp thresholds +{f:.1} / -{b:.1} mT"))
                .legend(|(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], REFERENCE.stroke_width(2))
                });
            chart
                .draw_series(DashedLineSeries::new(
                    [(-b, -5.0), (-b, 90.0)],
                    8,
                    5,
                    REFERENCE.stroke_width(2),
                ))
                .map_err(backend)?;
        }
        for state in [0u8, 1] {
            let c = if state == 0 { CLOSED } else { OPEN };
            let mut first = true;
            for w in pts.windows(2).filter(|w| w[1].2 == state) {
                let anno = chart
                    .draw_series(LineSeries::new(
                        [(w[0].0, w[0].1), (w[1].0, w[1].1)],
                        c.stroke_width(2),
                    ))
                    .map_err(backend)?;
                if first {
                    anno.label(format!("in State [{state}]"))
                        .legend(move |(x, y)| {
                            PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2))
                        });
                    first = false;
                }
            }
        }
        for s in scenery.switches.iter().filter(|s| s.module == i) {
            let c = switch_colour(s.to);
            // The snap takes milliseconds, less than a sample period: mark
            // it half way along the jump (forward above, back below, so two
            // switches at one field do not overlap), at its field, with a
            // head pointing the way the tilt jumps: up into State [1], down
            // out of it.
            let (theta, dy) = if s.to == 1 { (50.0, -24) } else { (40.0, 10) };
            chart
                .draw_series([EmptyElement::at((s.b_axis_mt, theta))
                    + Polygon::new(arrow_head(s.to == 1, 8), c.filled())
                    + Text::new(
                        format!("[{}] to [{}] at {:+.1} mT", s.from, s.to, s.b_axis_mt),
                        (if s.to == 1 { -175 } else { 12 }, dy),
                        (FONT, 15).into_font().color(&c),
                    )])
                .map_err(backend)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .draw()
            .map_err(backend)?;
    }
    Ok(())
}

/// A filled triangle of `size` pixels from its centre to its tip, pointing
/// up or down, in pixels about the point it marks (y grows downwards).
fn arrow_head(up: bool, size: i32) -> Vec<(i32, i32)> {
    let (tip, base) = if up {
        (-size, size / 2)
    } else {
        (size, -size / 2)
    };
    vec![(0, tip), (-size, base), (size, base)]
}

/// The in-plane field over time above the modules' states, with the global
/// code \[ij\] (module 0 first) written over each interval.
fn draw_states<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    samples: &[Sample],
    scenery: &Scenery,
) -> Result<(), PlotError> {
    let t = time_range(samples);
    let (top, bottom) = split(root, 0.42);
    let field: Vec<Line> = ["Bx", "By"]
        .iter()
        .enumerate()
        .map(|(k, name)| {
            Line::solid(
                *name,
                AXES[k],
                samples.iter().map(|s| (s.t_s, s.b_t[k] * 1e3)).collect(),
            )
        })
        .collect();
    series_panel(
        &top,
        "Field at the first module",
        "field (mT)",
        &t,
        &field,
        &[],
    )?;
    lanes_panel(
        &bottom,
        "States of the modules and the global code [ij]",
        &t,
        &state_lanes(samples, scenery),
        true,
    )
}

/// Heading over time with the switches marked, above the states.
fn draw_heading<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    samples: &[Sample],
    scenery: &Scenery,
) -> Result<(), PlotError> {
    let t = time_range(samples);
    let (top, bottom) = split(root, 0.72);
    let lines: Vec<Line> = (0..samples[0].modules.len())
        .map(|i| {
            let name = label_of(samples, scenery, i);
            let pts = samples
                .iter()
                .filter_map(|s| s.modules.get(i).map(|m| (s.t_s, m.psi_rad.to_degrees())))
                .collect();
            Line::solid(format!("{name} heading"), SERIES[i % SERIES.len()], pts)
        })
        .collect();
    let turned: Vec<String> = lines
        .iter()
        .map(|l| {
            let d = l.points.last().map_or(0.0, |p| p.1) - l.points.first().map_or(0.0, |p| p.1);
            format!("{d:+.1} deg")
        })
        .collect();
    series_panel(
        &top,
        &format!("Heading (turned {})", turned.join(", ")),
        "heading (deg)",
        &t,
        &lines,
        &scenery.switches,
    )?;
    lanes_panel(&bottom, "State", &t, &state_lanes(samples, scenery), false)
}

/// The edge of the water `wx` × `wy` (mm) a robot starting at `start` (mm)
/// crosses on its way in, as (the coordinate that crosses it, its
/// position): of the edges the start lies beyond, the nearest; the nearest
/// of all for a start in the water.
fn crossed_edge(start: [f64; 2], wx: [f64; 2], wy: [f64; 2]) -> (usize, f64) {
    // Each edge: (coordinate, position, the side that is dry: -1 below).
    let edges = [
        (0usize, wx[0], -1.0),
        (0, wx[1], 1.0),
        (1, wy[0], -1.0),
        (1, wy[1], 1.0),
    ];
    let distance = |e: &(usize, f64, f64)| (start[e.0] - e.1).abs();
    let nearest = |it: &mut dyn Iterator<Item = (usize, f64, f64)>| {
        it.min_by(|a, b| distance(a).total_cmp(&distance(b)))
    };
    let beyond = |e: &(usize, f64, f64)| e.2 * (start[e.0] - e.1) > 0.0;
    let (k, e, _) = nearest(&mut edges.into_iter().filter(beyond))
        .or_else(|| nearest(&mut edges.into_iter()))
        .unwrap_or((0, wx[0], -1.0));
    (k, e)
}

/// Module 0's position across the water's edge it crosses and along it,
/// with the edge, above its state and immersion.
fn draw_swim<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    samples: &[Sample],
    scenery: &Scenery,
) -> Result<(), PlotError> {
    let t = time_range(samples);
    let [wx, wy] = scenery.water_mm.ok_or(PlotError::NotApplicable("swim"))?;
    let m0 = |s: &Sample| s.modules.first().map(|m| [m.x_m * 1e3, m.y_m * 1e3]);
    let start = m0(&samples[0]).unwrap_or([0.0; 2]);
    let (across, edge) = crossed_edge(start, wx, wy);
    let along = 1 - across;
    let name = ["x", "y"];
    let coord = |k: usize| -> Vec<(f64, f64)> {
        samples
            .iter()
            .filter_map(|s| m0(s).map(|p| (s.t_s, p[k])))
            .collect()
    };
    let (a, rest) = split(root, 0.4);
    let (b, c) = split(&rest, 0.58);
    series_panel(
        &a,
        &format!("Across the water's edge (global {})", name[across]),
        &format!("{} (mm)", name[across]),
        &t,
        &[
            Line::solid(format!("robot {}", name[across]), SERIES[0], coord(across)),
            Line::level(
                format!("water's edge, {} = {edge:.0} mm", name[across]),
                edge,
                &t,
            ),
        ],
        &scenery.switches,
    )?;
    series_panel(
        &b,
        &format!("Along the edge (global {})", name[along]),
        &format!("{} (mm)", name[along]),
        &t,
        &[Line::solid(
            format!("robot {}", name[along]),
            SERIES[1],
            coord(along),
        )],
        &scenery.switches,
    )?;
    let trace = |f: &dyn Fn(&crate::robot::world::ModuleSample) -> u8| -> Vec<(f64, u8)> {
        samples
            .iter()
            .filter_map(|s| s.modules.first().map(|m| (s.t_s, f(m))))
            .collect()
    };
    lanes_panel(
        &c,
        "State and immersion",
        &t,
        &[
            (
                "state: high State [1], low State [0]".into(),
                trace(&|m| m.state),
            ),
            (
                "in the water: high yes, low no".into(),
                trace(&|m| u8::from(m.in_water)),
            ),
        ],
        false,
    )
}

/// Robot and cylinder along the robot's initial body Y (the push direction)
/// over time, above the state.
fn draw_push<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    samples: &[Sample],
    scenery: &Scenery,
) -> Result<(), PlotError> {
    let t = time_range(samples);
    let psi0 = samples[0].modules[0].psi_rad;
    let dir = [-psi0.sin(), psi0.cos()];
    let along = |p: [f64; 2]| (p[0] * dir[0] + p[1] * dir[1]) * 1e3;
    let robot: Vec<(f64, f64)> = samples
        .iter()
        .filter_map(|s| s.modules.first().map(|m| (s.t_s, along([m.x_m, m.y_m]))))
        .collect();
    let cylinder: Vec<(f64, f64)> = samples
        .iter()
        .filter_map(|s| s.cylinder_m.map(|c| (s.t_s, along(c))))
        .collect();
    let moved = |v: &[(f64, f64)]| v.last().map_or(0.0, |p| p.1) - v.first().map_or(0.0, |p| p.1);
    let (a, rest) = split(root, 0.4);
    let (b, c) = split(&rest, 0.67);
    let switches: Vec<Switch> = scenery
        .switches
        .iter()
        .filter(|s| s.module == 0)
        .cloned()
        .collect();
    series_panel(
        &a,
        &format!(
            "Robot centre along its body Y (moved {:+.1} mm)",
            moved(&robot)
        ),
        "position (mm)",
        &t,
        &[Line::solid("robot centre", SERIES[0], robot.clone())],
        &switches,
    )?;
    series_panel(
        &b,
        &format!(
            "Cylinder's rear face along the same line (moved {:+.1} mm)",
            moved(&cylinder)
        ),
        "position (mm)",
        &t,
        &[Line::solid("cylinder", SERIES[1], cylinder.clone())],
        &switches,
    )?;
    lanes_panel(&c, "State", &t, &state_lanes(samples, scenery)[..1], false)
}

/// The channel's width over time with its rest width, above module 0's
/// global y with the channel's y range, above the state.
fn draw_stent<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    samples: &[Sample],
    scenery: &Scenery,
) -> Result<(), PlotError> {
    let t = time_range(samples);
    let wall: Vec<(f64, f64)> = samples
        .iter()
        .filter_map(|s| s.wall_width_m.map(|w| (s.t_s, w * 1e3)))
        .collect();
    let widest = wall.iter().map(|p| p.1).fold(f64::MIN, f64::max);
    // The width at the end shows whether the wall kept its widening.
    let last = wall.last().map_or(f64::NAN, |p| p.1);
    let mut wall_lines = vec![Line::solid("channel width", SERIES[2], wall)];
    if let Some(rest) = scenery.wall_rest_mm {
        wall_lines.push(Line::level(format!("unloaded, {rest:.0} mm"), rest, &t));
    }
    let y: Vec<(f64, f64)> = samples
        .iter()
        .filter_map(|s| s.modules.first().map(|m| (s.t_s, m.y_m * 1e3)))
        .collect();
    let mut y_lines = vec![Line::solid("robot centre y", SERIES[0], y)];
    if let Some(ch) = scenery.channel_mm {
        y_lines.push(Line::level(
            format!("channel entrance, y = {:.0} mm", ch[0]),
            ch[0],
            &t,
        ));
    }
    let (a, rest) = split(root, 0.4);
    let (b, c) = split(&rest, 0.67);
    let switches: Vec<Switch> = scenery
        .switches
        .iter()
        .filter(|s| s.module == 0)
        .cloned()
        .collect();
    series_panel(
        &a,
        &format!("Channel width (widest {widest:.1} mm, at the end {last:.1} mm)"),
        "width (mm)",
        &t,
        &wall_lines,
        &switches,
    )?;
    series_panel(
        &b,
        "Robot along the channel",
        "global y (mm)",
        &t,
        &y_lines,
        &switches,
    )?;
    lanes_panel(&c, "State", &t, &state_lanes(samples, scenery)[..1], false)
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
        .caption("Field at the robot", (FONT, 22))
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

    #[test]
    fn a_switch_marker_points_the_way_the_tilt_jumps() {
        // Pixels grow downwards: into State [1] the tip is above the
        // mark, out of it below, and the base lies across the other side.
        let up = arrow_head(true, 8);
        let down = arrow_head(false, 8);
        assert_eq!(up[0], (0, -8));
        assert!(up[1..].iter().all(|p| p.1 > 0));
        assert_eq!(down[0], (0, 8));
        assert!(down[1..].iter().all(|p| p.1 < 0));
    }

    #[test]
    fn the_swim_plot_shows_the_edge_the_robot_crosses() {
        let (wx, wy) = ([0.0, 60.0], [-40.0, 40.0]);
        // Closer to the pool's lower edge than to x = 0, but dry only
        // across x = 0: the robot walks in across it.
        assert_eq!(crossed_edge([-30.0, -22.0], wx, wy), (0, 0.0));
        assert_eq!(crossed_edge([30.0, 55.0], wx, wy), (1, 40.0));
        // Beyond two edges (a corner): the nearer.
        assert_eq!(crossed_edge([70.0, 45.0], wx, wy), (1, 40.0));
        // In the water: the nearest edge.
        assert_eq!(crossed_edge([55.0, 0.0], wx, wy), (0, 60.0));
    }

    /// Two modules: the first crawls down, turns a quarter turn and crawls
    /// left, switching on the way; the second stays; a wall, a cylinder and
    /// water exist so that every plot applies.
    fn samples() -> Vec<Sample> {
        (0..50)
            .map(|k| {
                let t = k as f64 * 0.01;
                let m = ModuleSample {
                    label: "ys".into(),
                    x_m: if k < 25 { 0.0 } else { -(k - 25) as f64 * 1e-3 },
                    y_m: if k < 25 { -(k as f64) * 1e-3 } else { -0.025 },
                    psi_rad: if k < 25 {
                        0.0
                    } else {
                        -std::f64::consts::FRAC_PI_2
                    },
                    theta_a_rad: if (20..30).contains(&k) { 1.4 } else { 0.0 },
                    state: u8::from((20..30).contains(&k)),
                    extension_m: 0.0,
                    in_water: k > 40,
                    b_body_t: [0.0, 0.001 * (k as f64 - 20.0), 0.0],
                    b_t: [0.0; 3],
                };
                let still = ModuleSample {
                    label: "xs".into(),
                    state: 0,
                    ..m.clone()
                };
                Sample {
                    t_s: t,
                    b_t: [0.0, 0.01 * (k % 2) as f64, -0.005],
                    modules: vec![m, still],
                    wall_width_m: Some(0.031 + 1e-4 * k as f64),
                    cylinder_m: Some([0.0, 0.02 + 1e-4 * k as f64]),
                }
            })
            .collect()
    }

    fn scenery() -> Scenery {
        let info = |label: &str, axis| ModuleInfo {
            label: label.into(),
            axis,
            thresholds_mt: Some([14.8, 21.8]),
        };
        Scenery {
            modules: vec![info("ys", [0.0, 1.0]), info("xs", [1.0, 0.0])],
            water_mm: Some([[-10.0, 60.0], [-40.0, 40.0]]),
            channel_mm: Some([5.0, 60.0]),
            wall_rest_mm: Some(31.0),
            switches: vec![
                Switch {
                    t_s: 0.2,
                    module: 0,
                    from: 0,
                    to: 1,
                    b_body_mt: [0.0, 16.0, 0.0],
                    b_axis_mt: 16.0,
                },
                Switch {
                    t_s: 0.3,
                    module: 0,
                    from: 1,
                    to: 0,
                    b_body_mt: [0.0, -22.0, 0.0],
                    b_axis_mt: -22.0,
                },
            ],
        }
    }

    #[test]
    fn every_plot_applies_and_draws_as_svg_and_png() {
        let dir = std::env::temp_dir().join(format!("helmsman-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (s, sc) = (samples(), scenery());
        for plot in Plot::ALL {
            assert!(plot.applies(&s, &sc), "{plot:?}");
            let path = dir.join(format!("{}.svg", plot.name()));
            svg(plot, &path, &s, &sc).unwrap();
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(text.len() > 1000, "{plot:?} drew almost nothing");
            let png_path = dir.join(format!("{}.png", plot.name()));
            png(plot, &png_path, &s, &sc).unwrap();
            assert_eq!(&std::fs::read(&png_path).unwrap()[1..4], b"PNG");
        }
        // What each plot is for is in it.
        let read = |name: &str| std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
        let trajectory = read("trajectory");
        for word in ["start", "corner", "end", "switch to [1]", "switch to [0]"] {
            assert!(trajectory.contains(word), "trajectory: {word}");
        }
        let switching = read("switching");
        for word in ["+16.0 mT", "-22.0 mT", "+14.8", "body +Y", "body +X"] {
            assert!(switching.contains(word), "switching: {word}");
        }
        let states = read("states");
        for code in ["[00]", "[10]"] {
            assert!(states.contains(code), "states: {code}");
        }
        assert!(
            read("swim").contains("water&apos;s edge") || read("swim").contains("water's edge")
        );
        assert!(read("stent").contains("unloaded, 31 mm"));
        assert!(read("push").contains("cylinder"));
        fields_svg(&dir.join("fields.svg"), &s).unwrap();
        let fields = read("fields");
        for name in ["Bx", "By", "Bz"] {
            assert!(fields.contains(name), "{name}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_plot_without_its_subject_is_refused() {
        let mut s = samples();
        for x in &mut s {
            x.modules.truncate(1);
            x.wall_width_m = None;
            x.cylinder_m = None;
            x.modules[0].psi_rad = 0.0;
        }
        let bare = Scenery::default();
        for plot in [
            Plot::Switching,
            Plot::States,
            Plot::Heading,
            Plot::Swim,
            Plot::Push,
            Plot::Stent,
        ] {
            assert!(!plot.applies(&s, &bare), "{plot:?}");
            assert!(matches!(
                svg(
                    plot,
                    &std::env::temp_dir().join("helmsman-na.svg"),
                    &s,
                    &bare
                ),
                Err(PlotError::NotApplicable(_))
            ));
        }
        assert!(Plot::Trajectory.applies(&s, &bare));
    }

    #[test]
    fn nothing_to_plot_is_an_error() {
        let dir = std::env::temp_dir();
        assert!(matches!(
            svg(
                Plot::Trajectory,
                &dir.join("helmsman-empty.svg"),
                &[],
                &Scenery::default()
            ),
            Err(PlotError::Empty)
        ));
        let mut s = samples();
        s.iter_mut().for_each(|x| x.modules.clear());
        assert!(matches!(
            svg(
                Plot::Trajectory,
                &dir.join("helmsman-none.svg"),
                &s,
                &Scenery::default()
            ),
            Err(PlotError::NoModule)
        ));
    }

    #[test]
    fn axis_names_read_as_the_body_axes() {
        assert_eq!(axis_name([0.0, 1.0]), "body +Y");
        assert_eq!(axis_name([1.0, 0.0]), "body +X");
        assert_eq!(axis_name([0.0, -1.0]), "body -Y");
    }
}
