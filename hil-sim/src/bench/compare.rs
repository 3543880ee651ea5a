//! A run against its reference: the errors of one row of the table, the
//! Pareto front of a scene's rows and the slope of error against step.

use serde::Serialize;

use super::replay::{Fidelity, Outcome};

/// The errors of a run against the reference run of the same scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Errors {
    /// Largest distance between a module's (or the cylinder's) position
    /// and the reference's, or between the channel's widths, at the end and
    /// along the way ([`super::track`]), mm.
    pub pos_err_mm: f64,
    /// Largest difference of a module's heading, at the end and along the
    /// way, degrees.
    pub heading_err_deg: f64,
    /// Largest difference of a snap's time, s; `None` when the run does not
    /// snap in the same order as the reference (a qualitatively wrong run).
    pub switch_time_err_s: Option<f64>,
    /// Whether the snaps (module, direction) match the reference's in order.
    pub snaps_match: bool,
}

/// `run` against `reference` (both of the same scene).
pub fn errors(run: &Outcome, reference: &Outcome) -> Errors {
    let (a, r) = (&run.end, &reference.end);
    let mut pos: f64 = 0.0;
    let mut heading: f64 = 0.0;
    for (m, mr) in a.modules.iter().zip(&r.modules) {
        pos = pos.max((m.x_m - mr.x_m).hypot(m.y_m - mr.y_m) * 1e3);
        heading = heading.max((m.psi_rad - mr.psi_rad).to_degrees().abs());
    }
    if let (Some(c), Some(cr)) = (a.cylinder_m, r.cylinder_m) {
        pos = pos.max((c[0] - cr[0]).hypot(c[1] - cr[1]) * 1e3);
    }
    if let (Some(w), Some(wr)) = (a.wall_width_m, r.wall_width_m) {
        pos = pos.max((w - wr).abs() * 1e3);
    }
    let along = run.track.deviation(&reference.track);
    pos = pos.max(along.pos_mm);
    heading = heading.max(along.heading_deg);
    let snaps_match = run.snaps.len() == reference.snaps.len()
        && run
            .snaps
            .iter()
            .zip(&reference.snaps)
            .all(|(x, y)| x.0 == y.0 && x.2 == y.2);
    let switch_time_err_s = snaps_match.then(|| {
        run.snaps
            .iter()
            .zip(&reference.snaps)
            .map(|(x, y)| (x.1 - y.1).abs())
            .fold(0.0, f64::max)
    });
    Errors {
        pos_err_mm: pos,
        heading_err_deg: heading,
        switch_time_err_s,
        snaps_match,
    }
}

/// Which error a scene is judged by on its Pareto front: the quantity its
/// demonstration is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// Final position (crawling, swimming, pushing, the L path, the stent).
    PosErrMm,
    /// Final heading (rigid rotation).
    HeadingErrDeg,
    /// Snap times (switching, logic).
    SwitchTimeErrS,
}

impl Metric {
    /// The metric of the scene named `scene`.
    pub fn of_scene(scene: &str) -> Metric {
        match scene {
            "rotate" => Metric::HeadingErrDeg,
            "switching" | "logic" => Metric::SwitchTimeErrS,
            _ => Metric::PosErrMm,
        }
    }

    /// The value of this metric; a run whose snaps differ from the
    /// reference's is infinitely wrong whatever the metric.
    pub fn value(self, e: &Errors) -> f64 {
        if !e.snaps_match {
            return f64::INFINITY;
        }
        match self {
            Metric::PosErrMm => e.pos_err_mm,
            Metric::HeadingErrDeg => e.heading_err_deg,
            Metric::SwitchTimeErrS => e.switch_time_err_s.unwrap_or(f64::INFINITY),
        }
    }
}

/// One row of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Scene name.
    pub scene: String,
    /// Robot model level.
    pub fidelity: &'static str,
    /// Integrator (`-` at quasi-static fidelity).
    pub integrator: &'static str,
    /// Field model.
    pub field_model: &'static str,
    /// World step (s); with adaptive stepping, the mean step taken.
    pub dt_s: f64,
    /// Tolerance of adaptive stepping, if used.
    pub tol: Option<f64>,
    /// What was stepped: `world` (the world under recorded currents) or
    /// `simulator` (firmware core, coil plant and world per control tick).
    pub path: &'static str,
    /// Control ticks per second of the currents: the recording's (the
    /// board's) for world rows, the simulated device's for simulator rows.
    pub tick_hz: u32,
    /// Simulated time (s).
    pub sim_s: f64,
    /// Wall-clock time (s).
    pub wall_s: f64,
    /// CPU time of the thread that ran it (s).
    pub cpu_s: f64,
    /// Real-time factor on one core, sim_s / cpu_s.
    pub rtf: f64,
    /// Real-time factor counting the firmware path's cost too (the coil
    /// currents have to be computed at the control tick by someone).
    pub rtf_with_firmware: f64,
    /// See [`Errors::pos_err_mm`].
    pub pos_err_mm: Option<f64>,
    /// See [`Errors::heading_err_deg`].
    pub heading_err_deg: Option<f64>,
    /// See [`Errors::switch_time_err_s`].
    pub switch_time_err_s: Option<f64>,
    /// See [`Outcome::energy_drift`].
    pub energy_drift: Option<f64>,
    /// See [`Errors::snaps_match`].
    pub snaps_match: Option<bool>,
    /// Whether this is the scene file's own fidelity.
    pub default: bool,
    /// Whether no other row of the scene is both faster and more accurate.
    pub pareto: bool,
    /// Why the run failed, if it did (e.g. a step the integrator refuses).
    pub error: Option<String>,
}

impl Row {
    /// A row for a finished run.
    pub fn of(
        scene: &str,
        fid: &Fidelity,
        run: &Outcome,
        errors: &Errors,
        firmware_s_per_s: f64,
    ) -> Row {
        Row {
            scene: scene.into(),
            fidelity: fid.level_name(),
            integrator: fid.integrator_name(),
            field_model: fid.field_name(),
            // The steps are counted over every module.
            dt_s: if fid.adaptive.is_some() {
                run.sim_s * run.end.modules.len().max(1) as f64 / run.steps.max(1) as f64
            } else {
                fid.dt_s
            },
            tol: fid.adaptive.map(|(_, tol)| tol),
            path: "world",
            tick_hz: crate::scene::BOARD_TICK_HZ,
            sim_s: run.sim_s,
            wall_s: run.wall_s,
            cpu_s: run.cpu_s,
            // A clock that failed (NaN) gives rtf 0, never the best row.
            rtf: if run.cpu_s > 0.0 {
                run.sim_s / run.cpu_s
            } else {
                0.0
            },
            rtf_with_firmware: run.sim_s / (run.cpu_s + firmware_s_per_s * run.sim_s).max(1e-9),
            pos_err_mm: Some(errors.pos_err_mm),
            heading_err_deg: Some(errors.heading_err_deg),
            switch_time_err_s: errors.switch_time_err_s,
            energy_drift: run.energy_drift,
            snaps_match: Some(errors.snaps_match),
            default: false,
            pareto: false,
            error: None,
        }
    }

    /// A row for a run that failed.
    pub fn failed(scene: &str, fid: &Fidelity, error: String) -> Row {
        Row {
            scene: scene.into(),
            fidelity: fid.level_name(),
            integrator: fid.integrator_name(),
            field_model: fid.field_name(),
            dt_s: fid.dt_s,
            tol: fid.adaptive.map(|(_, tol)| tol),
            path: "world",
            tick_hz: crate::scene::BOARD_TICK_HZ,
            sim_s: 0.0,
            wall_s: 0.0,
            cpu_s: 0.0,
            rtf: 0.0,
            rtf_with_firmware: 0.0,
            pos_err_mm: None,
            heading_err_deg: None,
            switch_time_err_s: None,
            energy_drift: None,
            snaps_match: None,
            default: false,
            pareto: false,
            error: Some(error),
        }
    }

    /// The integrator as the tables name it, with the tolerance of adaptive
    /// stepping.
    pub fn integrator_label(&self) -> String {
        self.tol.map_or_else(
            || self.integrator.to_string(),
            |tol| format!("{} tol {tol:.0e}", self.integrator),
        )
    }

    /// The row's error by `metric` (infinite for a failed or wrong run).
    pub fn error_by(&self, metric: Metric) -> f64 {
        if self.error.is_some() || self.snaps_match != Some(true) {
            return f64::INFINITY;
        }
        let v = match metric {
            Metric::PosErrMm => self.pos_err_mm,
            Metric::HeadingErrDeg => self.heading_err_deg,
            Metric::SwitchTimeErrS => self.switch_time_err_s,
        };
        v.unwrap_or(f64::INFINITY)
    }
}

/// Relative difference of real-time factors below which two rows count as
/// equally fast: the best-of-N CPU times of one row moved by a few per cent
/// between runs of the bench on a shared machine, so a smaller difference
/// does not say which row is faster.
pub const TIMING_NOISE: f64 = 0.1;

/// Whether a row at (`rtf2`, `e2`) dominates one at (`rtf`, `err`): at least
/// as accurate and, within [`TIMING_NOISE`], at least as fast, and better
/// in one of the two beyond that noise.
///
/// With the noise allowance the relation is not transitive: a chain of rows
/// each a little slower and a little more accurate than the last can leave
/// only its end on the front, although that end is more than the noise
/// slower than its start. Errors have no allowance: a row better in the
/// last digits dominates.
pub fn dominates((rtf2, e2): (f64, f64), (rtf, err): (f64, f64)) -> bool {
    let k = 1.0 + TIMING_NOISE;
    e2 <= err && rtf2 * k >= rtf && (e2 < err || rtf2 > rtf * k)
}

/// Marks the rows on the Pareto front of (rtf up, error by `metric` down):
/// a row is on it when no other finished row [`dominates`] it.
pub fn mark_pareto(rows: &mut [Row], metric: Metric) {
    let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.rtf, r.error_by(metric))).collect();
    for (i, row) in rows.iter_mut().enumerate() {
        let (rtf, err) = points[i];
        row.pareto = row.error.is_none()
            && err.is_finite()
            && !points
                .iter()
                .enumerate()
                .any(|(j, &other)| j != i && dominates(other, (rtf, err)));
    }
}

/// Least-squares slope of log(error) against log(dt) over the points with
/// a finite positive error; `None` with fewer than two such points.
pub fn slope(points: &[(f64, f64)]) -> Option<f64> {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(dt, e)| *dt > 0.0 && e.is_finite() && *e > 0.0)
        .map(|(dt, e)| (dt.ln(), e.ln()))
        .collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(rtf: f64, err: f64) -> Row {
        let fid = Fidelity {
            fidelity: crate::scene::Fidelity::Dynamic,
            integrator: crate::integrate::Integrator::Rk4,
            dt_s: 1e-3,
            field_model: crate::scene::FieldModel::Uniform,
            adaptive: None,
        };
        let mut r = Row::failed("crawl", &fid, String::new());
        r.error = None;
        r.rtf = rtf;
        r.pos_err_mm = Some(err);
        r.snaps_match = Some(true);
        r
    }

    #[test]
    fn pareto_front_keeps_only_undominated_rows() {
        let mut rows = vec![row(10.0, 1.0), row(5.0, 0.1), row(4.0, 0.5), row(20.0, 2.0)];
        let mut failed = row(100.0, 0.0);
        failed.error = Some("refused".into());
        rows.push(failed);
        mark_pareto(&mut rows, Metric::PosErrMm);
        let front: Vec<bool> = rows.iter().map(|r| r.pareto).collect();
        assert_eq!(front, [true, true, false, true, false]);
    }

    #[test]
    fn rows_as_accurate_and_within_the_timing_noise_are_a_tie() {
        // Same error, 5 % apart: both on the front.
        let mut rows = vec![row(100.0, 1.0), row(105.0, 1.0)];
        mark_pareto(&mut rows, Metric::PosErrMm);
        assert!(rows.iter().all(|r| r.pareto));
        // Same error, 50 % apart: the slower is dominated.
        let mut rows = vec![row(100.0, 1.0), row(150.0, 1.0)];
        mark_pareto(&mut rows, Metric::PosErrMm);
        assert_eq!([rows[0].pareto, rows[1].pareto], [false, true]);
        // More accurate and within the noise: the faster-looking row is
        // dominated, its speed is not an advantage that was measured.
        let mut rows = vec![row(105.0, 1.0), row(100.0, 0.5)];
        mark_pareto(&mut rows, Metric::PosErrMm);
        assert_eq!([rows[0].pareto, rows[1].pareto], [false, true]);
    }

    #[test]
    fn slope_of_a_power_law_is_its_exponent() {
        let pts: Vec<(f64, f64)> = [1e-4, 2e-4, 4e-4, 8e-4]
            .iter()
            .map(|&h| (h, 3.0 * h * h))
            .collect();
        assert!((slope(&pts).unwrap() - 2.0).abs() < 1e-9);
        assert_eq!(slope(&pts[..1]), None);
    }
}
