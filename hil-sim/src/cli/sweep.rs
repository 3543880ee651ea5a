//! `hil-sim sweep`: a parameter study on every core (see [`crate::sweep`]),
//! written as a CSV and drawn as a heatmap (two parameters) or lines (one).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use rayon::prelude::*;

use crate::output::OutDir;
use crate::sweep::{self, Grid, Metrics, Param, Point};

/// The most worker threads `--jobs` asks for.
const MAX_JOBS: usize = 1024;

/// Arguments of `hil-sim sweep`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene: a built-in name, or a TOML file whose `{NAME}` placeholders
    /// take the swept values.
    #[arg(long)]
    pub scene: String,
    /// Gait script whose `{NAME}` placeholders take the swept values
    /// (without one, only the unit is studied: `bistable`).
    #[arg(long)]
    pub gait: Option<PathBuf>,
    /// A swept parameter: NAME=V1,V2,... or NAME=START:STOP:COUNT
    /// (repeatable; the grid is every combination).
    #[arg(long = "param", value_name = "NAME=VALUES", required = true)]
    pub params: Vec<String>,
    /// The metric drawn: bistable, dx_mm, dy_mm, forward_mm, speed_mm_s,
    /// dpsi_deg, final_state or switches (default: speed_mm_s with a gait,
    /// bistable without).
    #[arg(long)]
    pub plot: Option<String>,
    /// Where to write sweep.csv and sweep.png (default: out/sweep-SCENE, the
    /// scene's name made fit for a path as `run` makes it). The table is
    /// written as sweep.csv.partial and renamed when complete, so an earlier
    /// sweep's stays whole until then.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(long, allow_negative_numbers = true)]
    pub jobs: Option<usize>,
    /// Run only the K-th of N interleaved parts of the grid (1-based, K/N),
    /// as one task of a job array; the parts' CSVs concatenate.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Simulated time after each program's end, s.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub settle_s: f64,
}

/// Runs `hil-sim sweep`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let params = args
        .params
        .iter()
        .map(|p| Param::parse(p))
        .collect::<Result<Vec<_>, _>>()?;
    let grid = Grid::new(params)?;
    let metric = args.plot.clone().unwrap_or_else(|| {
        if args.gait.is_some() {
            "speed_mm_s".into()
        } else {
            "bistable".into()
        }
    });
    if !Metrics::COLUMNS.contains(&metric.as_str()) || metric == "failure" {
        anyhow::bail!(
            "--plot {metric:?}: one of {}",
            Metrics::COLUMNS[..8].join(", ")
        );
    }
    let (shard, shards) = parse_shard(args.shard.as_deref())?;
    if !(args.settle_s.is_finite() && (0.0..=3600.0).contains(&args.settle_s)) {
        anyhow::bail!(
            "--settle-s must be between 0 and 3600 s, got {}",
            args.settle_s
        );
    }
    if let Some(jobs) = args.jobs {
        if !(1..=MAX_JOBS).contains(&jobs) {
            anyhow::bail!("--jobs must be between 1 and {MAX_JOBS}, got {jobs}");
        }
    }

    // The templates: a scene file's text (a built-in scene has none), the
    // gait's text.
    let scene_text = if Path::new(&args.scene).is_file() {
        Some(crate::scene::Scene::read_text(Path::new(&args.scene))?)
    } else {
        // A built-in scene, or the loader's message naming the choices.
        crate::scenes::load(&args.scene)?;
        None
    };
    let gait_text = match &args.gait {
        Some(path) => Some(helmsman_gait::read_file(path).map_err(|e| anyhow::anyhow!("{e}"))?),
        None => None,
    };
    for p in &grid.params {
        let used = [&scene_text, &gait_text]
            .iter()
            .filter_map(|t| t.as_deref())
            .any(|t| sweep::placeholders(t).contains(&p.name));
        if !used {
            return Err(sweep::SweepError::Unused(p.name.clone()).into());
        }
    }
    let gait_name = args
        .gait
        .as_ref()
        .map_or(String::new(), |p| p.display().to_string());
    let scene_name = super::shown(&args.scene);
    let point_at = |index: usize| -> anyhow::Result<Point> {
        let values = grid.point(index);
        let at = || format!("scene {scene_name} at {}", label(&grid, &values));
        let scene = match &scene_text {
            Some(text) => {
                let text = sweep::substitute(text, &grid.params, &values, &args.scene)?;
                crate::scene::Scene::from_toml(&text).with_context(at)?
            }
            None => crate::scenes::load(&args.scene)?,
        };
        let program = match &gait_text {
            Some(text) => {
                let text = sweep::substitute(text, &grid.params, &values, &gait_name)?;
                let program = helmsman_gait::parse_str(&text, &gait_name)
                    .map_err(|e| anyhow::anyhow!("at {}: {e}", label(&grid, &values)))?;
                super::run::check_length(&program).map_err(|e| {
                    anyhow::anyhow!(
                        "at {}: {}: {e}",
                        label(&grid, &values),
                        super::shown(&gait_name)
                    )
                })?;
                Some(program)
            }
            None => None,
        };
        Point::new(scene, program).with_context(at)
    };
    // Every point is built, its scene's world with it, before any runs, so
    // that a template that fails at one value is reported before the
    // machine spends an hour, and before anything is written.
    let indices = grid.shard(shard, shards)?;
    let points = indices
        .iter()
        .map(|&i| point_at(i).map(|p| (i, p)))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let name = points.first().map_or("empty".to_string(), |(_, p)| {
        super::path_part(&p.scene.name)
    });

    // The output is opened before the grid runs, so that a path that
    // cannot be written is found before the machine spends an hour.
    let (out, named) = match &args.out {
        Some(dir) => (dir.clone(), OutDir::Given),
        None => (PathBuf::from(format!("out/sweep-{name}")), OutDir::Default),
    };
    let names = ["sweep.csv", "sweep.csv.partial", "sweep.png"].map(String::from);
    crate::output::check_dir_for(&out, &names, named)?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let csv = out.join("sweep.csv");
    // Written beside it and renamed over it once complete: an earlier
    // sweep's results stay whole until this one has its own, whatever
    // stops it on the way (Ctrl-C, a failing point, a full disk).
    let partial = out.join("sweep.csv.partial");
    let mut file = std::io::BufWriter::new(
        std::fs::File::create(&partial)
            .with_context(|| format!("creating {}", partial.display()))?,
    );

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()?;
    let bar = indicatif::ProgressBar::new(points.len() as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} points, {elapsed} ({eta} left)",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let started = std::time::Instant::now();
    let results: Vec<(usize, anyhow::Result<Metrics>)> = pool.install(|| {
        points
            .par_iter()
            .map(|(i, point)| {
                let m = sweep::run(point, args.settle_s);
                bar.inc(1);
                (*i, m)
            })
            .collect()
    });
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();

    let header: Vec<&str> = grid
        .params
        .iter()
        .map(|p| p.name.as_str())
        .chain(Metrics::COLUMNS)
        .collect();
    writeln!(file, "{}", header.join(","))?;
    let mut drawn = Vec::new();
    let mut failed = 0;
    for (i, result) in &results {
        let values = grid.point(*i);
        let metrics = match result {
            Ok(m) => m.clone(),
            Err(e) => {
                failed += 1;
                note!("point {}: {e:#}", label(&grid, &values));
                continue;
            }
        };
        if metrics.failure.is_some() {
            failed += 1;
        }
        let fields: Vec<String> = values.iter().map(|v| sweep::format_value(*v)).collect();
        writeln!(file, "{},{}", fields.join(","), metrics.csv())?;
        if let Some(v) = metrics.value(&metric) {
            drawn.push((values, v));
        }
    }
    file.flush()
        .with_context(|| format!("writing {}", partial.display()))?;
    drop(file);
    std::fs::rename(&partial, &csv)
        .with_context(|| format!("renaming {} to sweep.csv", partial.display()))?;
    let png = out.join("sweep.png");
    // A part of a grid with fewer points than parts may hold none: its CSV
    // is the header alone (the parts' files still concatenate), and a
    // picture of nothing is not drawn; an earlier sweep's is removed, so
    // that it is not read as this one's.
    if results.is_empty() {
        say!("wrote {}", super::shown(&csv.display().to_string()));
        if png.is_file() {
            std::fs::remove_file(&png)
                .with_context(|| format!("removing {}, an earlier sweep's", png.display()))?;
            say!(
                "removed {} (an earlier sweep's)",
                super::shown(&png.display().to_string())
            );
        }
        say!(
            "shard {}/{shards} holds none of the grid's {} point{}: the CSV has its header only, and no picture was drawn",
            shard + 1,
            grid.len(),
            if grid.len() == 1 { "" } else { "s" }
        );
        return Ok(());
    }
    picture(&png, &grid.params, &drawn, &metric)
        .with_context(|| format!("cannot draw {}", super::shown(&png.display().to_string())))?;
    // Written before the summary, so that a reader that stops early still
    // leaves a complete result behind.
    let every_point_failed = failed > 0 && failed == results.len();
    say!("wrote {}", super::shown(&csv.display().to_string()));
    say!("wrote {}", super::shown(&png.display().to_string()));
    say!(
        "{} point{} on {} threads in {wall:.1} s{}",
        results.len(),
        if results.len() == 1 { "" } else { "s" },
        pool.current_num_threads(),
        if failed > 0 {
            format!("; {failed} ended in a fault or an error (the failure column says which)")
        } else {
            String::new()
        }
    );
    // A study with no result is a failure to a script that runs it, even
    // though each point's failure is itself recorded.
    if every_point_failed {
        anyhow::bail!(
            "every point ended in a fault or an error; see the failure column of {}",
            super::shown(&csv.display().to_string())
        );
    }
    Ok(())
}

/// `K/N` as a 0-based part and a count; no shard is part 0 of 1.
fn parse_shard(text: Option<&str>) -> anyhow::Result<(usize, usize)> {
    let Some(text) = text else {
        return Ok((0, 1));
    };
    let bad = || anyhow::anyhow!("--shard {text:?}: want K/N with 1 <= K <= N");
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k - 1, n))
}

/// `a=1, b=2` for messages.
fn label(grid: &Grid, values: &[f64]) -> String {
    grid.params
        .iter()
        .zip(values)
        .map(|(p, v)| format!("{}={}", p.name, sweep::format_value(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Draws `metric` over the grid: a heatmap over the first two parameters
/// (the others' values overlaid, the last point drawn wins: sweep two to
/// read a map), or a line over the only one.
fn picture(
    path: &Path,
    params: &[Param],
    drawn: &[(Vec<f64>, f64)],
    metric: &str,
) -> anyhow::Result<()> {
    let root = BitMapBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let span = |values: &[f64]| {
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if lo.is_finite() && hi > lo {
            (lo, hi)
        } else if lo.is_finite() {
            (lo - 0.5, lo + 0.5)
        } else {
            (0.0, 1.0)
        }
    };
    let z: Vec<f64> = drawn
        .iter()
        .map(|(_, v)| *v)
        .filter(|v| v.is_finite())
        .collect();
    let (zlo, zhi) = span(&z);
    match params {
        [p] => {
            let (xlo, xhi) = span(&p.values);
            let mut chart = ChartBuilder::on(&root)
                .caption(format!("{metric} against {}", p.name), ("sans-serif", 24))
                .margin(20)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d(xlo..xhi, zlo..zhi)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc(p.name.as_str())
                .y_desc(metric)
                .axis_desc_style(("sans-serif", 18))
                .label_style(("sans-serif", 15))
                .draw()
                .map_err(plot_err)?;
            let mut line: Vec<(f64, f64)> = drawn.iter().map(|(v, m)| (v[0], *m)).collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(line.clone(), BLUE.stroke_width(2)))
                .map_err(plot_err)?;
            chart
                .draw_series(line.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))
                .map_err(plot_err)?;
        }
        [px, py, ..] => {
            let (xs, ys) = (sorted(&px.values), sorted(&py.values));
            let (main, bar) = root.split_horizontally(770);
            let mut chart = ChartBuilder::on(&main)
                .caption(
                    format!("{metric} over {} and {}", px.name, py.name),
                    ("sans-serif", 24),
                )
                .margin(20)
                .x_label_area_size(45)
                .y_label_area_size(70)
                .build_cartesian_2d(-0.5..xs.len() as f64 - 0.5, -0.5..ys.len() as f64 - 0.5)
                .map_err(plot_err)?;
            // Cells sit on whole numbers, one per value; a tick between two
            // cells has no label.
            let at = |values: &[f64], c: f64| {
                let i = c.round();
                if (c - i).abs() < 1e-6 && i >= 0.0 {
                    values
                        .get(i as usize)
                        .map_or(String::new(), |v| sweep::format_value(*v))
                } else {
                    String::new()
                }
            };
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(px.name.as_str())
                .y_desc(py.name.as_str())
                .axis_desc_style(("sans-serif", 18))
                .label_style(("sans-serif", 15))
                .x_labels(2 * xs.len() + 1)
                .y_labels(2 * ys.len() + 1)
                .x_label_formatter(&|c| at(&xs, *c))
                .y_label_formatter(&|c| at(&ys, *c))
                .draw()
                .map_err(plot_err)?;
            let colour = |v: f64| ViridisRGB::get_color_normalized(v, zlo, zhi);
            chart
                .draw_series(drawn.iter().filter_map(|(v, m)| {
                    let i = xs.iter().position(|x| *x == v[0])? as f64;
                    let j = ys.iter().position(|y| *y == v[1])? as f64;
                    Some(Rectangle::new(
                        [(i - 0.5, j - 0.5), (i + 0.5, j + 0.5)],
                        colour(*m).filled(),
                    ))
                }))
                .map_err(plot_err)?;
            // The colour scale.
            let mut scale = ChartBuilder::on(&bar)
                .margin_top(60)
                .margin_bottom(65)
                .y_label_area_size(80)
                .build_cartesian_2d(0.0..1.0, zlo..zhi)
                .map_err(plot_err)?;
            scale
                .configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .y_desc(metric)
                .axis_desc_style(("sans-serif", 18))
                .label_style(("sans-serif", 15))
                .draw()
                .map_err(plot_err)?;
            let steps = 100;
            scale
                .draw_series((0..steps).map(|k| {
                    let a = zlo + (zhi - zlo) * k as f64 / steps as f64;
                    let b = zlo + (zhi - zlo) * (k + 1) as f64 / steps as f64;
                    Rectangle::new([(0.0, a), (1.0, b)], colour(a).filled())
                }))
                .map_err(plot_err)?;
        }
        [] => {}
    }
    root.present().map_err(plot_err)?;
    Ok(())
}

/// The distinct values of `values`, ascending.
fn sorted(values: &[f64]) -> Vec<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn plot_err<E: std::error::Error>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing the sweep: {e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_checked() {
        assert_eq!(parse_shard(None).unwrap(), (0, 1));
        assert_eq!(parse_shard(Some("2/3")).unwrap(), (1, 3));
        for bad in ["0/3", "4/3", "x", "1/0", "1/"] {
            assert!(parse_shard(Some(bad)).is_err(), "{bad}");
        }
    }
}
