//! What a simulated run leaves behind: CSV files and plots.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use anyhow::Context as _;

use crate::plot::{self, ModuleInfo, Plot, Scenery, Switch};
use crate::robot::world::{Sample, World};
use crate::sim::Record;

/// The names of the files [`write()`] may put in its directory.
pub fn file_names() -> Vec<String> {
    ["coils.csv", "trajectory.csv", "switches.csv"]
        .into_iter()
        .map(String::from)
        .chain(Plot::ALL.iter().map(|p| format!("{}.png", p.name())))
        .collect()
}

/// Checks, before the work whose outputs go there, that [`write()`] can put
/// its files in `dir`; see [`check_dir_for`].
pub fn check_dir(dir: &Path, named: OutDir) -> anyhow::Result<()> {
    check_dir_for(dir, &file_names(), named)
}

/// Where an output directory came from, for the messages that refuse it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutDir {
    /// The user's `--out`.
    Given,
    /// The command's default, named after the scene.
    Default,
}

/// Checks, before the work whose outputs go there, that the files `names`
/// can be written in `dir` (an `--out` directory): that `dir` is a
/// directory, or can be created in the nearest directory above it that
/// exists, that this process may write there, and that none of the files
/// is there already as a directory or as a file it may not write. Refusing
/// up front keeps a run, a sweep or a served session from ending in an
/// error with its results lost or half written. Creates nothing, so that a
/// command refused later leaves nothing behind.
pub fn check_dir_for(dir: &Path, names: &[String], named: OutDir) -> anyhow::Result<()> {
    let shown = |p: &Path| crate::cli::shown(&p.display().to_string());
    let refuse = |why: String| match named {
        OutDir::Given => anyhow::anyhow!("--out {}: {why}", shown(dir)),
        OutDir::Default => anyhow::anyhow!(
            "the default output directory {}: {why} (choose another with --out)",
            shown(dir)
        ),
    };
    let mut at = dir;
    loop {
        match fs::metadata(at) {
            Ok(m) if m.is_dir() => break,
            Ok(_) if at == dir => return Err(refuse("is a file, not a directory".into())),
            Ok(_) => return Err(refuse(format!("{} is a file, not a directory", shown(at)))),
            // Missing (or under a file, which the next pass names): the
            // directory is created from the one above it.
            Err(e)
                if e.kind() == std::io::ErrorKind::NotFound
                    || e.raw_os_error() == Some(nix::libc::ENOTDIR) =>
            {
                match at.parent() {
                    Some(up) if !up.as_os_str().is_empty() => at = up,
                    // A relative path's first component is created in the
                    // working directory.
                    _ => {
                        at = Path::new(".");
                        break;
                    }
                }
            }
            Err(e) => return Err(refuse(format!("cannot examine {} ({e})", shown(at)))),
        }
    }
    use nix::unistd::AccessFlags;
    nix::unistd::access(at, AccessFlags::W_OK | AccessFlags::X_OK).map_err(|e| {
        refuse(format!(
            "cannot create files in {} ({})",
            shown(at),
            e.desc()
        ))
    })?;
    if at != dir {
        // The directory is still to be made: nothing is in the way.
        return Ok(());
    }
    for name in names {
        let path = dir.join(name);
        match fs::metadata(&path) {
            Ok(m) if m.is_dir() => {
                return Err(refuse(format!(
                    "{} is a directory, where the file {name} is written",
                    shown(&path)
                )))
            }
            Ok(_) => nix::unistd::access(&path, AccessFlags::W_OK)
                .map_err(|e| refuse(format!("cannot write {} ({})", shown(&path), e.desc())))?,
            Err(_) => {}
        }
    }
    Ok(())
}

/// Writes into `dir`: `coils.csv` (per sample: tick, state, setpoints,
/// currents and the centre field); when the scene has a world,
/// `trajectory.csv`; with a robot, `switches.csv` (every change of state
/// with the field that made it, see [`switches_csv`]) and every plot of
/// [`Plot::ALL`] that applies, as PNG. `world` is the world after the run
/// (the records carry its samples; it adds the switches and the scenery).
/// Also removes the files of [`file_names`] an earlier run left in `dir`
/// that this one did not write: the directory holds one run's results,
/// never another scene's beside them.
pub fn write(
    dir: &Path,
    records: &[Record],
    tick_hz: u32,
    world: Option<&World>,
) -> anyhow::Result<Outputs> {
    let written = write_files(dir, records, tick_hz, world)?;
    let mut removed = Vec::new();
    for name in file_names() {
        let path = dir.join(name);
        if !written.contains(&path) && path.is_file() {
            fs::remove_file(&path)
                .with_context(|| format!("cannot remove {}, an earlier run's", path.display()))?;
            removed.push(path);
        }
    }
    Ok(Outputs { written, removed })
}

/// What [`write()`] did to its directory.
#[derive(Debug)]
pub struct Outputs {
    /// The files written.
    pub written: Vec<PathBuf>,
    /// An earlier run's files removed.
    pub removed: Vec<PathBuf>,
}

impl Outputs {
    /// One line per file, as `run` and `serve` print them.
    pub fn lines(&self) -> impl Iterator<Item = String> + '_ {
        let shown = |p: &PathBuf| crate::cli::shown(&p.display().to_string());
        let written = self
            .written
            .iter()
            .map(move |p| format!("wrote {}", shown(p)));
        let removed = self
            .removed
            .iter()
            .map(move |p| format!("removed {} (an earlier run's; this run has none)", shown(p)));
        written.chain(removed)
    }
}

/// [`write`]'s files.
fn write_files(
    dir: &Path,
    records: &[Record],
    tick_hz: u32,
    world: Option<&World>,
) -> anyhow::Result<Vec<PathBuf>> {
    fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut written = Vec::new();

    let mut coils = String::from(
        "t_s,tick,state,sp_x_mt,sp_y_mt,sp_z_mt,i_x_a,i_y_a,i_z_a,bx_mt,by_mt,bz_mt\n",
    );
    // Divided, not multiplied by the tick's length: tick 1607900 at 10 kHz
    // is 160.79 s, where the product prints 160.79000000000002.
    let hz = f64::from(tick_hz.max(1));
    for r in records {
        let _ = writeln!(
            coils,
            "{},{},{:?},{},{},{},{},{},{},{},{},{}",
            r.tick as f64 / hz,
            r.tick,
            r.state,
            r.setpoint_mt[0],
            r.setpoint_mt[1],
            r.setpoint_mt[2],
            r.current_a[0],
            r.current_a[1],
            r.current_a[2],
            r.field_mt[0],
            r.field_mt[1],
            r.field_mt[2],
        );
    }
    let path = dir.join("coils.csv");
    fs::write(&path, coils).with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path);

    let samples = samples(records);
    let Some(first) = samples.first() else {
        return Ok(written);
    };
    let mut csv = Sample::csv_header(first.modules.len());
    csv.push('\n');
    for s in &samples {
        csv.push_str(&s.csv_row());
        csv.push('\n');
    }
    let path = dir.join("trajectory.csv");
    fs::write(&path, csv).with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path);
    if first.modules.is_empty() {
        return Ok(written);
    }

    let scenery = world.map(|w| scenery(w, &samples)).unwrap_or_default();
    let path = dir.join("switches.csv");
    fs::write(&path, switches_csv(&scenery))
        .with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path);
    for p in Plot::ALL {
        if p.applies(&samples, &scenery) {
            let path = dir.join(format!("{}.png", p.name()));
            plot::png(p, &path, &samples, &scenery)
                .with_context(|| format!("cannot draw {}", path.display()))?;
            written.push(path);
        }
    }
    Ok(written)
}

/// The world samples of the records.
pub fn samples(records: &[Record]) -> Vec<Sample> {
    records.iter().filter_map(|r| r.world.clone()).collect()
}

/// The header of `switches.csv`.
pub const SWITCHES_HEADER: &str =
    "t_s,module,label,from,to,bx_body_mt,by_body_mt,bz_body_mt,axis,b_axis_mt,threshold_mt";

/// `switches.csv`: one row per switch, with the field at the module in its
/// body frame, the switching axis, the field along it, and the model's
/// slow-ramp threshold for that direction (forward for a switch to State
/// \[1\], the negative back threshold for one to \[0\]; empty when the unit
/// has none).
pub fn switches_csv(scenery: &Scenery) -> String {
    let mut csv = format!("{SWITCHES_HEADER}\n");
    for s in &scenery.switches {
        let info = scenery.modules.get(s.module);
        let threshold = info
            .and_then(|m| m.thresholds_mt)
            .map(|[f, b]| if s.to == 1 { f } else { -b })
            .map(|v| v.to_string())
            .unwrap_or_default();
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            s.t_s,
            s.module,
            info.map_or("", |m| m.label.as_str()),
            s.from,
            s.to,
            s.b_body_mt[0],
            s.b_body_mt[1],
            s.b_body_mt[2],
            info.map_or_else(String::new, |m| plot::axis_name(m.axis)),
            s.b_axis_mt,
            threshold
        );
    }
    csv
}

/// One line per switch, for a person: when, which module, and the field
/// along its switching axis against the model's slow-ramp threshold.
pub fn describe_switches(scenery: &Scenery) -> Vec<String> {
    scenery
        .switches
        .iter()
        .map(|s| {
            let info = scenery.modules.get(s.module);
            let label = info.map_or("?", |m| m.label.as_str());
            let axis = info.map_or_else(String::new, |m| plot::axis_name(m.axis));
            let threshold = info
                .and_then(|m| m.thresholds_mt)
                .map(|[f, b]| {
                    let v = if s.to == 1 { f } else { -b };
                    format!(" (slow-ramp threshold {v:+.2} mT)")
                })
                .unwrap_or_default();
            format!(
                "switch: m{} {label} [{}] -> [{}] at {:.3} s under {:+.2} mT along {axis}{threshold}",
                s.module, s.from, s.to, s.t_s, s.b_axis_mt
            )
        })
        .collect()
}

/// What the plots need from `world` beyond `samples`: each module's
/// switching axis and thresholds, the water, the channel, and every switch
/// with the field at its instant.
///
/// The switching axis is the direction of the unit's net moment in State
/// \[1\] (body frame): the field component along it does the work that
/// opens the unit. The field at a switch is interpolated linearly in time
/// between the samples around it (the samples are 10 ms apart; the field
/// the coils make changes little within that).
pub fn scenery(world: &World, samples: &[Sample]) -> Scenery {
    let modules = world
        .modules
        .iter()
        .map(|m| {
            let open = m.unit.open_angle().unwrap_or(std::f64::consts::FRAC_PI_2);
            let mn = m.unit.net_moment(open);
            let len = mn[0].hypot(mn[1]);
            let axis = if len > 0.0 {
                [mn[0] / len, mn[1] / len]
            } else {
                [0.0, 1.0]
            };
            let thresholds_mt = m
                .unit
                .switching_fields(axis)
                .ok()
                .map(|t| [t.forward_t * 1e3, t.back_t * 1e3]);
            ModuleInfo {
                label: m.label.clone(),
                axis,
                thresholds_mt,
            }
        })
        .collect::<Vec<_>>();
    let mut switches: Vec<Switch> = world
        .modules
        .iter()
        .enumerate()
        .flat_map(|(i, m)| {
            let axis = modules[i].axis;
            m.snaps.iter().map(move |&(t, snap)| {
                let b = body_field_at(samples, i, t).map(|v| v * 1e3);
                Switch {
                    t_s: t,
                    module: i,
                    from: snap.from.digit(),
                    to: snap.to.digit(),
                    b_body_mt: b,
                    b_axis_mt: b[0] * axis[0] + b[1] * axis[1],
                }
            })
        })
        .collect();
    switches.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let mm = |v: [f64; 2]| v.map(|x| x * 1e3);
    Scenery {
        modules,
        water_mm: world.water.as_ref().map(|w| [mm(w.x_range), mm(w.y_range)]),
        channel_mm: world.wall.as_ref().map(|w| mm(w.y_range)),
        wall_rest_mm: world.wall.as_ref().map(|w| w.rest_width * 1e3),
        switches,
    }
}

/// Module `i`'s body-frame field (T) at time `t`, linear between the
/// samples around it (the nearest one outside their span).
fn body_field_at(samples: &[Sample], i: usize, t: f64) -> [f64; 3] {
    let field = |s: &Sample| s.modules.get(i).map_or([0.0; 3], |m| m.b_body_t);
    let k = samples.partition_point(|s| s.t_s < t);
    match (
        k.checked_sub(1).and_then(|j| samples.get(j)),
        samples.get(k),
    ) {
        (Some(a), Some(b)) if b.t_s > a.t_s => {
            let f = (t - a.t_s) / (b.t_s - a.t_s);
            let (fa, fb) = (field(a), field(b));
            [0, 1, 2].map(|c| fa[c] + f * (fb[c] - fa[c]))
        }
        (_, Some(b)) => field(b),
        (Some(a), None) => field(a),
        (None, None) => [0.0; 3],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::world::ModuleSample;

    fn sample(t: f64, by: f64) -> Sample {
        Sample {
            t_s: t,
            b_t: [0.0, by, 0.0],
            modules: vec![ModuleSample {
                label: "ys".into(),
                x_m: 0.0,
                y_m: 0.0,
                psi_rad: 0.0,
                theta_a_rad: 0.0,
                state: 0,
                extension_m: 0.0,
                in_water: false,
                b_body_t: [0.0, by, 0.0],
                b_t: [0.0, by, 0.0],
            }],
            wall_width_m: None,
            cylinder_m: None,
        }
    }

    #[test]
    fn the_field_at_a_switch_is_interpolated_between_samples() {
        let s = [sample(0.0, 0.0), sample(0.01, 0.001), sample(0.02, 0.002)];
        assert!((body_field_at(&s, 0, 0.0125)[1] - 0.00125).abs() < 1e-15);
        assert_eq!(body_field_at(&s, 0, -1.0)[1], 0.0);
        assert_eq!(body_field_at(&s, 0, 5.0)[1], 0.002);
        assert_eq!(body_field_at(&[], 0, 5.0), [0.0; 3]);
    }

    #[test]
    fn a_ys_and_an_xs_unit_switch_along_body_y_and_body_x() {
        let scene = crate::scenes::load("logic").unwrap();
        let world = World::from_scene(&scene).unwrap();
        let sc = scenery(&world, &[]);
        assert_eq!(plot::axis_name(sc.modules[0].axis), "body +Y");
        assert_eq!(plot::axis_name(sc.modules[1].axis), "body +X");
        // The thresholds along each unit's own axis are those of
        // `hil-sim threshold` (a YS unit along +Y): the XS unit is the YS
        // one turned a quarter turn.
        let ys = sc.modules[0].thresholds_mt.unwrap();
        let xs = sc.modules[1].thresholds_mt.unwrap();
        for k in 0..2 {
            assert!((ys[k] - xs[k]).abs() < 1e-9 * ys[k], "{ys:?} {xs:?}");
        }
        assert!(ys[0] > 0.0 && ys[1] > ys[0], "{ys:?}");
        assert_eq!(switches_csv(&sc), format!("{SWITCHES_HEADER}\n"));
    }
}
