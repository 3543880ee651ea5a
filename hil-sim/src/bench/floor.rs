//! The floor of the world path's cost: the equations of a scene of free
//! units (no friction, water, wall or cylinder) in the uniform field,
//! stepped by classical RK4 in one plain loop, every constant taken once,
//! no trait object, dynamic call or allocation per step.
//!
//! It is what the world path computes, written out by hand: per step the
//! currents at the step's midpoint (straight between ticks), the uniform
//! field, per unit the body-frame field, four slopes of the tilt angle, a
//! snap located by bisection on the step length, and the overdamped turn
//! by the midpoint rule. The world path's RK4 rows are judged against it
//! (`bench::suite`: the same step, the ratio of their speeds), and a test
//! checks that the two agree to round-off. It has no stability check: it
//! is only run at steps the world path accepted.

use crate::coil::{FieldModel, Rig};
use crate::robot::unit::magnet::SIGNS;
use crate::robot::unit::{Phase, Snap};
use crate::robot::world::World;
use crate::scene::{self, Scene};

use super::clock::Stopwatch;
use super::replay::Outcome;
use super::CoilLog;

/// Bisection halvings locating a snap, as the world path's event search.
const BISECTIONS: u32 = 40;

/// Why a scene has no floor.
pub fn unsupported(scene: &Scene) -> Option<&'static str> {
    let other = [
        scene::Model::Friction,
        scene::Model::Water,
        scene::Model::Wall,
        scene::Model::Cylinder,
    ];
    if other.iter().any(|m| scene.has(*m)) {
        Some("the floor covers free units only")
    } else if !scene.has(scene::Model::Robot) {
        Some("the floor needs a robot")
    } else {
        None
    }
}

/// One unit's constants and state.
struct Unit1 {
    lx: f64,
    /// θe factor over Le.
    a: f64,
    /// 3 E I / Le³.
    beam: f64,
    /// D H / Lc.
    dh_lc: f64,
    /// Σ cos φ0, Σ sin φ0, Σ s cos φ0, Σ s sin φ0, times the disk moment.
    sums: [f64; 4],
    damping: f64,
    /// The facets' spin (kg m²) and the rows' m Lx² (kg m²): the tilt
    /// inertia is `inertia + rows cos² θa`.
    inertia: f64,
    rows: f64,
    stop: f64,
    drag: f64,
    pinned: bool,
    /// Hysteresis levels: the barrier plus and minus the band.
    open_at: f64,
    close_at: f64,
    open: bool,
    theta: f64,
    omega: f64,
    psi: f64,
    snaps: Vec<(f64, Snap)>,
}

impl Unit1 {
    fn new(m: &crate::robot::world::Module, drag: f64) -> Unit1 {
        let p = &m.unit.params;
        let mut sums = [0.0; 4];
        for (phi, s) in m.unit.magnetisation.angles_rad().iter().zip(SIGNS) {
            let (sn, cs) = phi.sin_cos();
            sums[0] += cs;
            sums[1] += sn;
            sums[2] += s * cs;
            sums[3] += s * sn;
        }
        let md = p.disk_moment();
        Unit1 {
            lx: p.lx_m,
            a: p.theta_e_factor / p.le_m,
            beam: 3.0 * p.e_pa * p.beam_area_moment() / (p.le_m * p.le_m * p.le_m),
            dh_lc: p.hinge_rigidity() * p.h_m / p.lc_m,
            sums: sums.map(|v| v * md),
            damping: p.damping,
            inertia: p.inertia,
            rows: p.row_term(),
            stop: p.contact_stiffness,
            drag,
            pinned: m.pinned,
            open_at: m.tracker.barrier + m.tracker.band,
            close_at: m.tracker.barrier - m.tracker.band,
            open: m.tracker.phase == Phase::Open,
            theta: m.tilt.theta_a,
            omega: m.tilt.omega,
            psi: m.pose.psi,
            snaps: Vec::new(),
        }
    }

    /// θa'' at (θ, ω) under the body-frame in-plane field (bx, by): the
    /// unit model's equation (docs/robot-model.md §2) written out.
    #[inline(always)]
    fn accel(&self, th: f64, om: f64, bx: f64, by: f64) -> f64 {
        let (s, c) = th.sin_cos();
        let d0 = self.lx * (s + c - 1.0);
        let d1 = self.lx * (c - s);
        let u = self.a * d0;
        let q = 1.0 + u * u;
        let te = u.atan();
        let te1 = self.a * d1 / q;
        let du = 4.0
            * (2.0 * self.beam * d0 * d1
                + 4.0 * self.dh_lc * th
                + self.dh_lc * (th - te) * (1.0 - te1));
        let stop = if th < 0.0 {
            -self.stop * th
        } else if th > std::f64::consts::FRAC_PI_2 {
            -self.stop * (th - std::f64::consts::FRAC_PI_2)
        } else {
            0.0
        };
        let [sc, ss, sgc, sgs] = self.sums;
        let mag = c * (sgc * by - sgs * bx) - s * (ss * by + sc * bx);
        let rows = self.rows * c;
        (-du + stop - self.damping * om + mag + rows * s * om * om) / (self.inertia + rows * c)
    }

    /// One RK4 step of `h` from (θ, ω).
    #[inline(always)]
    fn rk4(&self, th: f64, om: f64, h: f64, bx: f64, by: f64) -> (f64, f64) {
        let a1 = self.accel(th, om, bx, by);
        let (t2, o2) = (th + 0.5 * h * om, om + 0.5 * h * a1);
        let a2 = self.accel(t2, o2, bx, by);
        let (t3, o3) = (th + 0.5 * h * o2, om + 0.5 * h * a2);
        let a3 = self.accel(t3, o3, bx, by);
        let (t4, o4) = (th + h * o3, om + h * a3);
        let a4 = self.accel(t4, o4, bx, by);
        (
            th + h / 6.0 * (om + 2.0 * o2 + 2.0 * o3 + o4),
            om + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        )
    }

    /// Advances by `h` from time `t` under the global field `b`.
    fn step(&mut self, t: f64, h: f64, b: [f64; 3]) {
        let (s, c) = self.psi.sin_cos();
        let (bx, by) = (c * b[0] + s * b[1], -s * b[0] + c * b[1]);
        let (mut now, end) = (t, t + h);
        while end - now > 1e-12 * h {
            let level = if self.open {
                self.close_at
            } else {
                self.open_at
            };
            let rest = end - now;
            let (th, om) = self.rk4(self.theta, self.omega, rest, bx, by);
            let g0 = self.theta - level;
            let crossed = |g1: f64| (g0 < 0.0 && g1 >= 0.0) || (g0 > 0.0 && g1 <= 0.0);
            if !crossed(th - level) {
                (self.theta, self.omega, now) = (th, om, end);
            } else {
                let (mut lo, mut hi, mut x_hi) = (0.0, rest, (th, om));
                for _ in 0..BISECTIONS {
                    let mid = 0.5 * (lo + hi);
                    let xm = self.rk4(self.theta, self.omega, mid, bx, by);
                    if crossed(xm.0 - level) {
                        (hi, x_hi) = (mid, xm);
                    } else {
                        lo = mid;
                    }
                }
                (self.theta, self.omega) = x_hi;
                now += hi;
            }
            // The phase with hysteresis, as the world's tracker keeps it.
            let to_open = !self.open && self.theta >= self.open_at;
            let to_closed = self.open && self.theta <= self.close_at;
            if to_open || to_closed {
                let (from, to) = if to_open {
                    (Phase::Closed, Phase::Open)
                } else {
                    (Phase::Open, Phase::Closed)
                };
                self.snaps.push((now, Snap { from, to }));
                self.open = to_open;
            }
        }
        if self.pinned {
            return;
        }
        // The overdamped turn, by the midpoint rule.
        let (s, c) = self.theta.sin_cos();
        let [sc, ss, sgc, sgs] = self.sums;
        let mn = [c * sc - s * sgs, c * ss + s * sgc];
        let rate = |bx: f64, by: f64| (mn[0] * by - mn[1] * bx) / self.drag;
        let psi0 = self.psi;
        let r1 = rate(bx, by);
        let (sm, cm) = (psi0 + 0.5 * h * r1).sin_cos();
        let r2 = rate(cm * b[0] + sm * b[1], -sm * b[0] + cm * b[1]);
        self.psi = psi0 + h * r2;
    }
}

/// Steps `scene`'s free units by RK4 at `dt` under `log`'s currents in the
/// uniform field, as [`super::replay::replay`] does with the world; `None`
/// when the scene is not one of free units.
pub fn run(scene: &Scene, log: &CoilLog, dt: f64) -> Option<Outcome> {
    if unsupported(scene).is_some() {
        return None;
    }
    let mut world = World::from_scene(scene).ok()?;
    let per_amp = Rig::default().per_amp([0.0; 3], FieldModel::Uniform);
    let drag = world.rotation_drag;
    let mut units: Vec<Unit1> = world.modules.iter().map(|m| Unit1::new(m, drag)).collect();
    let (tick_s, n) = (log.tick_s(), log.currents.len());
    let currents = &log.currents;
    let total = log.duration_s();
    let steps = super::replay::fixed_steps(total, dt);
    let started = Stopwatch::start();
    let mut t = 0.0;
    for i in 0..steps {
        let h = if i + 1 == steps {
            total - (steps - 1) as f64 * dt
        } else {
            dt
        };
        // The currents at the midpoint, straight between the ends of its
        // tick, and their uniform field.
        let x = (t + 0.5 * h) / tick_s;
        let k = (x.floor().max(0.0) as usize).min(n - 1);
        let f = (x - k as f64).clamp(0.0, 1.0);
        let a = if k == 0 { [0.0; 3] } else { currents[k - 1] };
        let c = currents[k];
        let mut b = [0.0; 3];
        for axis in 0..3 {
            let i_a = a[axis] * (1.0 - f) + c[axis] * f;
            for (bj, pj) in b.iter_mut().zip(per_amp[axis]) {
                *bj += i_a * pj;
            }
        }
        for u in units.iter_mut() {
            u.step(t, h, b);
        }
        t += h;
    }
    let took = started.elapsed();
    // The end state, put into the world so that it reads as the world's.
    for (m, u) in world.modules.iter_mut().zip(units) {
        m.tilt.theta_a = u.theta;
        m.tilt.omega = u.omega;
        m.pose.psi = u.psi;
        m.tracker.phase = if u.open { Phase::Open } else { Phase::Closed };
        m.snaps = u.snaps;
    }
    world.time = t;
    Some(Outcome::of(&world, total, took, steps))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::compare::errors;
    use crate::bench::replay::{replay, Fidelity};
    use helmsman_protocol::{Segment, Waveform};

    /// The floor and the world path at RK4 1e-4 s on the switching scene's
    /// two units, through a snap open and back: the same equations, so the
    /// same end state and snap times but for round-off.
    #[test]
    fn the_floor_agrees_with_the_world_path() {
        let scene = crate::scenes::load("switching").unwrap();
        let segments = [
            Segment {
                duration_us: 200_000,
                repeat: 1,
                axes: [Waveform::ZERO, Waveform::constant(24.0), Waveform::ZERO],
            },
            Segment {
                duration_us: 200_000,
                repeat: 1,
                axes: [Waveform::ZERO, Waveform::constant(-24.0), Waveform::ZERO],
            },
        ];
        let log = crate::bench::suite::record(&segments).unwrap();
        let fid = Fidelity {
            integrator: crate::integrate::Integrator::Rk4,
            dt_s: 1e-4,
            field_model: scene::FieldModel::Uniform,
            adaptive: None,
            ..Fidelity::of(&scene)
        };
        let world = replay(&scene, &log, &fid).unwrap();
        let floor = run(&scene, &log, 1e-4).unwrap();
        assert!(world.snaps.len() >= 2, "{:?}", world.snaps);
        let e = errors(&floor, &world);
        assert!(e.snaps_match, "{:?} vs {:?}", floor.snaps, world.snaps);
        assert!(e.switch_time_err_s.unwrap() < 1e-12, "{e:?}");
        assert!(e.heading_err_deg < 1e-9, "{e:?}");
        for (f, w) in floor.end.modules.iter().zip(&world.end.modules) {
            assert!((f.theta_a_rad - w.theta_a_rad).abs() < 1e-12, "{f:?} {w:?}");
        }
        assert!(run(&crate::scenes::load("crawl").unwrap(), &log, 1e-4).is_none());
    }
}
