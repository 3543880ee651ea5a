//! Parameter studies: one scene and gait script run at every point of a
//! grid of named parameters.
//!
//! The scene (when it is a file) and the gait script are templates: each
//! `{name}` in their text is replaced by the point's value of parameter
//! `name` before they are parsed, so any number either file holds can be
//! swept (a gait's frequency and amplitude, a scene's friction or a unit's
//! hinge width) without a list of sweepable keys to keep up to date. Each
//! point runs through the same path as `hil-sim run` (firmware core, coils,
//! world) and is reduced to a few [`Metrics`].

use std::fmt;

use crate::scene::Scene;
use crate::sim::Simulator;

/// One swept parameter: its name (the `{name}` of the templates) and the
/// values it takes, in the order given.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Name, as written between braces in the templates.
    pub name: String,
    /// The values, as numbers.
    pub values: Vec<f64>,
}

/// Why a parameter or a template was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// `--param` not of the form `NAME=VALUES`.
    #[error("--param {0:?}: want NAME=V1,V2,... or NAME=START:STOP:COUNT")]
    Syntax(String),
    /// A parameter name that is not a plain identifier.
    #[error("--param {0:?}: a name is letters, digits and underscores")]
    Name(String),
    /// A value that is not a finite number.
    #[error("--param {name}: {value:?} is not a finite number")]
    Value {
        /// The parameter.
        name: String,
        /// The text that is not a number.
        value: String,
    },
    /// A `START:STOP:COUNT` range with a bad count.
    #[error("--param {0}: a range needs a COUNT between 2 and 10000")]
    Count(String),
    /// The same name given twice.
    #[error("--param {0} is given twice")]
    Twice(String),
    /// A parameter that neither template mentions.
    #[error("parameter {0} appears in neither the scene nor the gait script (write {{{0}}} where its value goes)")]
    Unused(String),
    /// A placeholder left in a template after substitution.
    #[error("{file} has a placeholder {{{name}}} that no --param gives")]
    Unbound {
        /// Which template.
        file: String,
        /// The placeholder.
        name: String,
    },
    /// A grid too large to run in one part.
    #[error(
        "the grid has {0} points; at most {MAX_POINTS} are run at once (split it with --shard)"
    )]
    TooLarge(usize),
    /// A part of a grid (`--shard K/N`) too large to run.
    #[error("part {part}/{parts} of the grid has {points} of its {total} points; at most {MAX_POINTS} are run at once (split it into more parts)")]
    ShardTooLarge {
        /// The part, 1-based as `--shard` writes it.
        part: usize,
        /// How many parts.
        parts: usize,
        /// The points of this part.
        points: usize,
        /// The points of the whole grid.
        total: usize,
    },
    /// A grid whose number of points does not fit in a machine word.
    #[error(
        "the grid has more points than can be counted (more than {})",
        usize::MAX
    )]
    Uncountable,
}

/// The most points one sweep (or one part of a sharded one) runs.
pub const MAX_POINTS: usize = 100_000;

impl Param {
    /// Parses `NAME=V1,V2,...` or `NAME=START:STOP:COUNT` (COUNT values
    /// evenly spaced from START to STOP inclusive).
    pub fn parse(text: &str) -> Result<Param, SweepError> {
        let (name, values) = text
            .split_once('=')
            .ok_or_else(|| SweepError::Syntax(text.to_string()))?;
        let name = name.trim();
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(SweepError::Name(text.to_string()));
        }
        let number = |v: &str| -> Result<f64, SweepError> {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| SweepError::Value {
                    name: name.to_string(),
                    value: v.trim().to_string(),
                })
        };
        let parts: Vec<&str> = values.split(':').collect();
        let values = match parts[..] {
            [start, stop, count] => {
                let (start, stop) = (number(start)?, number(stop)?);
                let count: usize = count
                    .trim()
                    .parse()
                    .ok()
                    .filter(|n| (2..=10_000).contains(n))
                    .ok_or_else(|| SweepError::Count(name.to_string()))?;
                // Rounded to 1e-9 so that 0.1 steps print as 0.3, not
                // 0.30000000000000004, in the templates and the CSV; a
                // value too large for its billionths is already whole. The
                // weighted sum of the ends stays finite where their
                // difference would not (-1e308:1e308).
                (0..count)
                    .map(|i| {
                        let t = i as f64 / (count - 1) as f64;
                        let v = start * (1.0 - t) + stop * t;
                        if v.abs() < 1e15 {
                            (v * 1e9).round() / 1e9
                        } else {
                            v
                        }
                    })
                    .collect()
            }
            [list] => list.split(',').map(number).collect::<Result<_, _>>()?,
            _ => return Err(SweepError::Syntax(text.to_string())),
        };
        Ok(Param {
            name: name.to_string(),
            values,
        })
    }
}

/// A grid: the cartesian product of the parameters' values, the last
/// parameter varying fastest.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The parameters, in the order given.
    pub params: Vec<Param>,
}

impl Grid {
    /// A grid of `params`; refuses a name given twice or a grid whose
    /// points cannot be counted. [`MAX_POINTS`] applies to what one run
    /// takes of it ([`Grid::shard`]), so a grid of a job array's many parts
    /// may be far larger.
    pub fn new(params: Vec<Param>) -> Result<Grid, SweepError> {
        for (i, p) in params.iter().enumerate() {
            if params[..i].iter().any(|q| q.name == p.name) {
                return Err(SweepError::Twice(p.name.clone()));
            }
        }
        params
            .iter()
            .try_fold(1usize, |a, p| a.checked_mul(p.values.len()))
            .ok_or(SweepError::Uncountable)?;
        Ok(Grid { params })
    }

    /// The indices of part `part` (0-based) of `parts` interleaved parts:
    /// every `parts`-th point from `part`. Refuses a part of more than
    /// [`MAX_POINTS`], naming the part when there are several.
    pub fn shard(&self, part: usize, parts: usize) -> Result<Vec<usize>, SweepError> {
        let total = self.len();
        let parts = parts.max(1);
        let points = total.saturating_sub(part).div_ceil(parts);
        if points > MAX_POINTS {
            return Err(if parts == 1 {
                SweepError::TooLarge(total)
            } else {
                SweepError::ShardTooLarge {
                    part: part + 1,
                    parts,
                    points,
                    total,
                }
            });
        }
        Ok((part..total).step_by(parts).collect())
    }

    /// Number of points (1 for a grid of no parameters).
    pub fn len(&self) -> usize {
        self.params
            .iter()
            .map(|p| p.values.len())
            .fold(1usize, |a, n| a.saturating_mul(n))
    }

    /// Whether the grid has no points (a parameter with no values).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values of point `index` (0-based, the last parameter fastest).
    pub fn point(&self, mut index: usize) -> Vec<f64> {
        let mut values = vec![0.0; self.params.len()];
        for (slot, p) in values.iter_mut().zip(&self.params).rev() {
            let n = p.values.len();
            *slot = p.values[index % n];
            index /= n;
        }
        values
    }
}

/// `v` as the templates and the CSV write it: the shortest decimal that
/// reads back as `v`, in exponent form when it is very large or small.
pub fn format_value(v: f64) -> String {
    if v != 0.0 && !(1e-6..1e15).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Replaces every `{name}` of `text` by its value at `values`; fails on a
/// placeholder left unreplaced (a brace pair around an identifier), naming
/// `file`. TOML's own braces (inline tables) never enclose a bare name.
pub fn substitute(
    text: &str,
    params: &[Param],
    values: &[f64],
    file: &str,
) -> Result<String, SweepError> {
    let mut out = text.to_string();
    for (p, v) in params.iter().zip(values) {
        out = out.replace(&format!("{{{}}}", p.name), &format_value(*v));
    }
    if let Some(name) = placeholders(&out).into_iter().next() {
        return Err(SweepError::Unbound {
            file: file.to_string(),
            name,
        });
    }
    Ok(out)
}

/// The names written as `{name}` in `text`.
pub fn placeholders(text: &str) -> Vec<String> {
    let mut found = Vec::new();
    let mut rest = text;
    while let Some(open) = rest.find('{') {
        let after = &rest[open + 1..];
        match after.find('}') {
            Some(close)
                if close > 0
                    && after[..close]
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_') =>
            {
                let name = after[..close].to_string();
                if !found.contains(&name) {
                    found.push(name);
                }
                rest = &after[close + 1..];
            }
            _ => rest = after,
        }
    }
    found
}

/// What one point of a sweep came to.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// Whether module 0's unit is bistable at this point's parameters.
    pub bistable: bool,
    /// Net displacement of module 0 along global x over the run (mm).
    pub dx_mm: f64,
    /// Net displacement along global y (mm).
    pub dy_mm: f64,
    /// Net displacement along the module's starting body Y, its crawl
    /// axis (mm).
    pub forward_mm: f64,
    /// `forward_mm` over the program's duration (mm/s).
    pub speed_mm_s: f64,
    /// Net turn (degrees, counter-clockwise).
    pub dpsi_deg: f64,
    /// Module 0's stable state at the end (0 or 1).
    pub final_state: u8,
    /// How many times module 0 changed state.
    pub switches: u32,
    /// Why the run ended in a failure, if it did, as a sentence: the
    /// device's refusal of the program or its latched fault (in words, with
    /// the simulated time it latched), a program that did not end, or the
    /// world's error.
    pub failure: Option<String>,
}

impl Metrics {
    /// A point that moved nothing and did not fail: where [`run`] starts.
    pub fn at_rest(bistable: bool) -> Metrics {
        Metrics {
            bistable,
            dx_mm: 0.0,
            dy_mm: 0.0,
            forward_mm: 0.0,
            speed_mm_s: 0.0,
            dpsi_deg: 0.0,
            final_state: 0,
            switches: 0,
            failure: None,
        }
    }

    /// The CSV column names, in the order of [`Metrics::csv`].
    pub const COLUMNS: [&'static str; 9] = [
        "bistable",
        "dx_mm",
        "dy_mm",
        "forward_mm",
        "speed_mm_s",
        "dpsi_deg",
        "final_state",
        "switches",
        "failure",
    ];

    /// The metric called `name` as a number (for pictures).
    pub fn value(&self, name: &str) -> Option<f64> {
        Some(match name {
            "bistable" => f64::from(u8::from(self.bistable)),
            "dx_mm" => self.dx_mm,
            "dy_mm" => self.dy_mm,
            "forward_mm" => self.forward_mm,
            "speed_mm_s" => self.speed_mm_s,
            "dpsi_deg" => self.dpsi_deg,
            "final_state" => f64::from(self.final_state),
            "switches" => f64::from(self.switches),
            _ => return None,
        })
    }

    /// The values as CSV fields.
    pub fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{}",
            u8::from(self.bistable),
            self.dx_mm,
            self.dy_mm,
            self.forward_mm,
            self.speed_mm_s,
            self.dpsi_deg,
            self.final_state,
            self.switches,
            self.failure.as_deref().map(csv_text).unwrap_or_default()
        )
    }
}

/// `text` as one CSV field: quoted, with quotes doubled and control
/// characters escaped, so that a row stays one line.
fn csv_text(text: &str) -> String {
    format!("\"{}\"", crate::cli::shown(text).replace('"', "\"\""))
}

/// What a point needs: its scene and, unless only the unit is studied, its
/// gait program; and what the world built from the scene when the point was
/// checked gives the run, so that the run does not build it again.
pub struct Point {
    /// The scene at this point.
    pub scene: Scene,
    /// The compiled gait at this point, if a gait was given.
    pub program: Option<helmsman_gait::Program>,
    /// Whether the first module's unit is bistable.
    bistable: bool,
    /// The world at its start.
    start: crate::robot::world::Sample,
}

impl Point {
    /// A point of `scene` and `program`, refused now if the scene's world
    /// cannot be built (a unit parameter out of its range, say), as
    /// `hil-sim run` would refuse it: every point is checked so before any
    /// runs, and a point that is in the grid is one that runs.
    pub fn new(
        scene: Scene,
        program: Option<helmsman_gait::Program>,
    ) -> Result<Point, crate::scene::SceneError> {
        let world = crate::robot::world::World::from_scene(&scene)?;
        Ok(Point {
            bistable: world.modules.first().is_some_and(|m| m.unit.is_bistable()),
            start: world.sample(),
            scene,
            program,
        })
    }
}

impl fmt::Debug for Point {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Point")
            .field("scene", &self.scene.name)
            .field("program", &self.program.as_ref().map(|p| p.duration_s()))
            .finish()
    }
}

/// Runs `point` as `hil-sim run` would (with `settle_s` of zero field
/// after the program) and reduces it to [`Metrics`]. Without a program
/// only the unit is looked at.
pub fn run(point: &Point, settle_s: f64) -> anyhow::Result<Metrics> {
    let mut metrics = Metrics::at_rest(point.bistable);
    let Some(program) = &point.program else {
        return Ok(metrics);
    };
    let start = &point.start;
    let mut sim = Simulator::new(&point.scene)?;
    // A refusal by the device (a program longer than it stores) is this
    // point's result, as a fault is.
    if let Err(e) = sim.start_program(&program.segments) {
        metrics.failure = Some(crate::cli::run::start_error(&e));
        return Ok(metrics);
    }
    let hz = f64::from(sim.tick_hz());
    let budget = ((program.duration_s() + 10.0) * hz) as u64;
    if !sim.run_until_idle(budget) {
        metrics.failure = Some("the program did not end".into());
    }
    sim.drive((settle_s * hz) as u64);
    if let Some(fault) = sim.device().fault() {
        metrics.failure = Some(format!(
            "{} at {:.3} s",
            helmsman_gait::explain::fault(&fault.fault),
            fault.tick as f64 / hz
        ));
    }
    if let Some(e) = sim.world_error() {
        metrics.failure = Some(e.to_string());
    }
    let samples = crate::output::samples(sim.records());
    let (Some(first), Some(end)) = (start.modules.first(), samples.last()) else {
        return Ok(metrics);
    };
    let Some(last) = end.modules.first() else {
        return Ok(metrics);
    };
    let (dx, dy) = (last.x_m - first.x_m, last.y_m - first.y_m);
    // Body Y at the start: global (-sin psi, cos psi).
    let forward = -dx * first.psi_rad.sin() + dy * first.psi_rad.cos();
    metrics.dx_mm = dx * 1e3;
    metrics.dy_mm = dy * 1e3;
    metrics.forward_mm = forward * 1e3;
    metrics.speed_mm_s = forward * 1e3 / program.duration_s().max(f64::MIN_POSITIVE);
    metrics.dpsi_deg = (last.psi_rad - first.psi_rad).to_degrees();
    metrics.final_state = last.state;
    let mut state = first.state;
    for s in &samples {
        if let Some(m) = s.modules.first() {
            if m.state != state {
                metrics.switches += 1;
                state = m.state;
            }
        }
    }
    Ok(metrics)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_parse_lists_and_ranges_and_name_what_is_wrong() {
        let p = Param::parse("f=1, 2,4").unwrap();
        assert_eq!(p.values, vec![1.0, 2.0, 4.0]);
        let r = Param::parse("amp=5:15:3").unwrap();
        assert_eq!(r.values, vec![5.0, 10.0, 15.0]);
        assert_eq!(
            Param::parse("f"),
            Err(SweepError::Syntax("f".into())),
            "no ="
        );
        assert!(matches!(Param::parse("a b=1"), Err(SweepError::Name(_))));
        assert!(matches!(
            Param::parse("f=1,x"),
            Err(SweepError::Value { value, .. }) if value == "x"
        ));
        assert!(matches!(
            Param::parse("f=1,NaN"),
            Err(SweepError::Value { .. })
        ));
        assert!(matches!(Param::parse("f=1:2:1"), Err(SweepError::Count(_))));
        // A range out to the largest numbers keeps every value finite.
        let wide = Param::parse("f=-1e308:1e308:3").unwrap();
        assert_eq!(wide.values, vec![-1e308, 0.0, 1e308]);
        let far = Param::parse("f=1:1e308:3").unwrap();
        assert_eq!(far.values, vec![1.0, 5e307, 1e308]);
        assert!(matches!(
            Param::parse("f=1:2:3:4"),
            Err(SweepError::Syntax(_))
        ));
    }

    #[test]
    fn the_grid_is_the_product_last_parameter_fastest() {
        let grid = Grid::new(vec![
            Param::parse("a=1,2").unwrap(),
            Param::parse("b=10,20,30").unwrap(),
        ])
        .unwrap();
        assert_eq!(grid.len(), 6);
        let points: Vec<_> = (0..6).map(|i| grid.point(i)).collect();
        assert_eq!(points[0], vec![1.0, 10.0]);
        assert_eq!(points[1], vec![1.0, 20.0]);
        assert_eq!(points[3], vec![2.0, 10.0]);
        assert_eq!(points[5], vec![2.0, 30.0]);
        assert!(matches!(
            Grid::new(vec![
                Param::parse("a=1").unwrap(),
                Param::parse("a=2").unwrap()
            ]),
            Err(SweepError::Twice(_))
        ));
        let (a, b) = (
            Param::parse("a=0:1:10000").unwrap(),
            Param::parse("b=0:1:10000").unwrap(),
        );
        let big = Grid::new(vec![a.clone(), b]).unwrap();
        assert_eq!(big.shard(0, 1), Err(SweepError::TooLarge(100_000_000)));
        // The limit is on what one part runs: a thousand parts of 100 000.
        let part = big.shard(999, 1000).unwrap();
        assert_eq!(part.len(), MAX_POINTS);
        assert_eq!(part[..2], [999, 1999]);
        assert_eq!(
            big.shard(0, 999),
            Err(SweepError::ShardTooLarge {
                part: 1,
                parts: 999,
                points: 100_101,
                total: 100_000_000
            })
        );
        let e = big.shard(0, 999).unwrap_err().to_string();
        assert!(e.contains("part 1/999") && e.contains("100101"), "{e}");
        assert_eq!(grid.shard(1, 4).unwrap(), [1, 5]);
        assert_eq!(grid.shard(0, 1).unwrap(), [0, 1, 2, 3, 4, 5]);
        let five = (0..5)
            .map(|i| Param {
                name: format!("p{i}"),
                values: a.values.clone(),
            })
            .collect();
        assert_eq!(Grid::new(five), Err(SweepError::Uncountable));
    }

    #[test]
    fn templates_take_values_and_keep_tomls_own_braces() {
        let params = vec![Param::parse("f=2").unwrap(), Param::parse("a=10").unwrap()];
        let text = "y = { square = \"{a} mT\", frequency = \"{f} Hz\" }";
        assert_eq!(placeholders(text), vec!["a".to_string(), "f".to_string()]);
        let out = substitute(text, &params, &[2.0, 10.0], "gait").unwrap();
        assert_eq!(out, "y = { square = \"10 mT\", frequency = \"2 Hz\" }");
        assert_eq!(format_value(1e308), "1e308");
        assert_eq!(format_value(0.3), "0.3");
        assert_eq!(format_value(-2.5e-9), "-2.5e-9");
        assert_eq!(
            substitute("x = \"{g} mT\"", &params, &[2.0, 10.0], "gait.toml"),
            Err(SweepError::Unbound {
                file: "gait.toml".into(),
                name: "g".into()
            })
        );
    }

    #[test]
    fn a_failure_is_one_quoted_csv_field_on_one_line() {
        let m = Metrics {
            failure: Some("the \"x\" axis, then\nthe \u{1b}[2J rest".into()),
            ..Metrics::at_rest(true)
        };
        assert_eq!(
            m.csv(),
            "1,0,0,0,0,0,0,0,\"the \"\"x\"\" axis, then\\nthe \\u{1b}[2J rest\""
        );
    }

    #[test]
    fn a_crawl_point_moves_forward_and_an_unbistable_unit_is_seen() {
        let scene = crate::scenes::load("crawl").unwrap();
        let gait =
            "name = \"t\"\nheading = \"0 deg\"\n[[step]]\nduration = \"2 s\"\nframe = \"body\"\n\
                    y = { square = \"10 mT\", frequency = \"2 Hz\" }\n\
                    z = { square = \"10 mT\", frequency = \"2 Hz\", phase = \"90 deg\" }\n";
        let program = helmsman_gait::parse_str(gait, "t").unwrap();
        let m = run(&Point::new(scene.clone(), Some(program)).unwrap(), 0.0).unwrap();
        assert!(m.bistable && m.failure.is_none(), "{m:?}");
        // The quarter-period gait, 4 periods: about 3 mm a period forward.
        assert!(m.forward_mm > 4.0 && m.speed_mm_s > 2.0, "{m:?}");
        assert_eq!(m.switches, 0);
        let mut thick = scene;
        thick.robot[0].unit.lt_mm = Some(1.5);
        let m = run(&Point::new(thick, None).unwrap(), 0.0).unwrap();
        assert!(
            !m.bistable,
            "a 1.5 mm hinge is past the study's bistable range"
        );
    }
}
