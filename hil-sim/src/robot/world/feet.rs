//! Ground contact of a module: how the out-of-plane torque shares the weight
//! between the two rows of facets, and how Coulomb friction on the rows turns
//! the unit's extension into crawling.
//!
//! Reduced model (project convention, docs/robot-model.md "Crawling"):
//!
//! * The unit's two rows of facets are its feet: the front row (facets 1 and
//!   4, body +Y) and the rear row (facets 2 and 3, body −Y), `spacing` apart.
//!   The unit's extension (study eq. 1, `2 Lx sin θa`) lies along body Y and
//!   moves the rows apart.
//! * The out-of-plane torque of the field on the disks, `τ = m_net × B`, has a
//!   body-X component `m_net,Y Bz` (the in-plane moments of an opened YS unit
//!   point along +Y). It tips the sheet about body X: moment balance of the
//!   sheet on the ground gives `N_front = W/2 − τ_X / spacing`, clamped to
//!   `[0, W]` (a row with no load has lifted off).
//! * Each row slides under a regularised Coulomb law
//!   `f = −μ N tanh(v / v_slip)`, and the sheet is massless in its plane: the
//!   friction forces and any external force balance at every instant.
//!
//! Nothing here names a direction: the displacement follows from the sign of
//! `τ_X` while the unit opens and closes, and the symmetry of the model makes
//! a single-axis drive give zero net motion.

/// Normal loads on the two rows (N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Support {
    /// Load on the front row (body +Y side).
    pub front: f64,
    /// Load on the rear row (body −Y side).
    pub rear: f64,
}

/// Shares `weight` (N) between the rows under an out-of-plane torque about
/// body X `tau_x` (N m; positive lifts the front), rows `spacing` (m) apart.
pub fn support(weight: f64, tau_x: f64, spacing: f64) -> Support {
    let front = (0.5 * weight - tau_x / spacing).clamp(0.0, weight);
    Support {
        front,
        rear: weight - front,
    }
}

/// The regularised Coulomb law of the feet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Friction coefficient.
    pub mu: f64,
    /// Velocity (m/s) below which friction grows linearly (stick) and above
    /// which it saturates at `μ N` (slip).
    pub v_slip: f64,
}

/// One sliding contact in the force balance: capacity `μ N` (N) and its
/// velocity `a v + b` as a function of the unknown `v`.
#[derive(Debug, Clone, Copy)]
pub struct Contact {
    /// Saturated friction force `μ N` (N).
    pub capacity: f64,
    /// Coefficient of the unknown velocity.
    pub a: f64,
    /// Velocity offset (m/s).
    pub b: f64,
}

/// Speed (m/s) at which a residual viscous drag on the sheet equals the
/// largest friction capacity. The drag keeps the massless balance solvable
/// when the external force exceeds what friction can hold (the sheet then
/// slides at a finite speed); it is far above every speed of the robot, so
/// it does not change the stick–slip balance otherwise.
const RESIDUAL_SPEED: f64 = 1e3;

/// Smallest capacity (N) the residual drag is scaled on, so that a sheet with
/// no load at all still has a finite, solvable balance.
const MIN_CAPACITY: f64 = 1e-6;

/// Solves `Σ capacity_k tanh((a_k v + b_k)/v_slip) + c v = force` for `v`
/// (every `a_k > 0`, so the left side increases with `v`).
///
/// `force` is the external force on the sheet along the same axis (N).
///
/// Newton's method on the monotone residual, safeguarded by a bracket that
/// every evaluation narrows (Numerical Recipes' `rtsafe`): a Newton step
/// that leaves the bracket, or does not at least halve the step before it,
/// is replaced by bisection. It starts where the contact of largest
/// capacity sticks, which is near the answer whenever one row holds, and
/// ends when a step is below `1e-12 v_slip`, as the plain bisection it
/// replaced did (that needed about 65 halvings from its bracket, each with
/// one `tanh` per contact; this takes a handful of steps).
pub fn balance(friction: &Friction, contacts: &[Contact], force: f64) -> f64 {
    balance_with(friction, contacts, force, 0.0)
}

/// [`balance`] with a further linear term `linear v` on the left (N s/m).
pub fn balance_with(friction: &Friction, contacts: &[Contact], force: f64, linear: f64) -> f64 {
    let cap: f64 = contacts.iter().map(|c| c.capacity).fold(0.0, f64::max);
    let c_lin = cap.max(MIN_CAPACITY) / RESIDUAL_SPEED + linear;
    let inv_slip = 1.0 / friction.v_slip;
    // The residual and its derivative (> 0: c_lin alone is positive).
    let g = |v: f64| -> (f64, f64) {
        let (mut sum, mut slope) = (c_lin * v - force, c_lin);
        for k in contacts {
            let t = ((k.a * v + k.b) * inv_slip).tanh();
            sum += k.capacity * t;
            slope += k.capacity * k.a * inv_slip * (1.0 - t * t);
        }
        (sum, slope)
    };
    // Bracket: beyond every offset and past what the residual drag needs.
    let span = contacts
        .iter()
        .map(|k| (k.b / k.a).abs())
        .fold(0.0, f64::max)
        + (force.abs() + contacts.iter().map(|k| k.capacity).sum::<f64>()) / c_lin
        + friction.v_slip;
    let tol = 1e-12 * friction.v_slip;
    let (mut lo, mut hi) = (-span, span);
    // Narrowed by the residual's sign at each contact's sticking point:
    // the root lies near the sticking point of a row that holds, and the
    // residual is nearly flat between sticking points, so a bracket as wide
    // as the residual drag's would leave Newton's steps to its bisection.
    // It starts at the largest contact's sticking point inside the bracket.
    let mut start = None;
    let mut largest = f64::NEG_INFINITY;
    for k in contacts {
        let p = -k.b / k.a;
        if !(p > lo && p < hi) {
            continue;
        }
        let (r, _) = g(p);
        if r == 0.0 {
            return p;
        }
        if k.capacity > largest {
            largest = k.capacity;
            start = Some((k, p, r));
        }
        if r > 0.0 {
            hi = p;
        } else {
            lo = p;
        }
    }
    // If that contact can hold the rest of the balance, the root is where
    // its own term cancels the rest as the rest stands at its sticking point
    // (exact if the rest did not change with v): Newton's steps then only
    // correct for the rest's change, where from the sticking point itself
    // they would creep up the flat part of its tanh.
    let mut v = match start {
        Some((k, p, r)) if r.abs() < k.capacity => {
            p + friction.v_slip / k.a * (-r / k.capacity).atanh()
        }
        Some((_, p, _)) => p,
        None => 0.0,
    }
    .clamp(lo, hi);
    let (mut step, mut last_step) = (hi - lo, hi - lo);
    for _ in 0..200 {
        let (r, slope) = g(v);
        if r == 0.0 {
            return v;
        }
        if r > 0.0 {
            hi = v;
        } else {
            lo = v;
        }
        let newton = v - r / slope;
        // Converged: checked before the bracket, since a step this small
        // can round to `v` itself, which the bracket test would refuse.
        if (newton - v).abs() <= tol {
            return newton;
        }
        let before = last_step;
        last_step = step;
        if newton > lo && newton < hi && (newton - v).abs() < 0.5 * before.abs() {
            step = newton - v;
            v = newton;
        } else {
            let mid = 0.5 * (lo + hi);
            step = mid - v;
            v = mid;
        }
        if step.abs() <= tol || hi - lo <= tol {
            return v;
        }
    }
    v
}

/// The rows' friction force on the sheet along body Y (N) when its centre
/// moves at `u` (m/s) and the unit extends at `ext_rate` (m/s), and its
/// derivative with respect to `u` (N s/m, never positive): what accelerates
/// a body with in-plane inertia.
pub fn friction_force(friction: &Friction, load: Support, ext_rate: f64, u: f64) -> (f64, f64) {
    let inv_slip = 1.0 / friction.v_slip;
    let half = 0.5 * ext_rate;
    let mut force = 0.0;
    let mut slope = 0.0;
    for (n, v) in [(load.front, u + half), (load.rear, u - half)] {
        let cap = friction.mu * n;
        let t = (v * inv_slip).tanh();
        force -= cap * t;
        slope -= cap * inv_slip * (1.0 - t * t);
    }
    (force, slope)
}

/// Velocities (m/s, along body Y) of the front and rear rows when the unit
/// extends at `ext_rate` (m/s), with an external force `force_y` (N) on the
/// sheet and an `extra` contact capacity (N) that moves with the centre (a
/// wall).
pub fn row_velocities(
    friction: &Friction,
    load: Support,
    ext_rate: f64,
    force_y: f64,
    extra: Option<f64>,
) -> (f64, f64) {
    row_velocities_with(friction, load, ext_rate, force_y, extra, 0.0)
}

/// [`row_velocities`] with a linear term `linear v` on the left of the balance.
pub fn row_velocities_with(
    friction: &Friction,
    load: Support,
    ext_rate: f64,
    force_y: f64,
    extra: Option<f64>,
    linear: f64,
) -> (f64, f64) {
    // Unknown: the centre's velocity u; the rows move at u ± ext_rate / 2.
    // Solving for the centre keeps the residual drag symmetric between the
    // rows, so equal loads give exactly zero centre motion.
    let half = 0.5 * ext_rate;
    let rows = [
        Contact {
            capacity: friction.mu * load.front,
            a: 1.0,
            b: half,
        },
        Contact {
            capacity: friction.mu * load.rear,
            a: 1.0,
            b: -half,
        },
    ];
    // The rows, and the wall after them where there is one: no heap at any
    // step.
    let all = [
        rows[0],
        rows[1],
        Contact {
            capacity: extra.unwrap_or(0.0),
            a: 1.0,
            b: 0.0,
        },
    ];
    let contacts = if extra.is_some() { &all[..] } else { &all[..2] };
    let centre = balance_with(friction, contacts, force_y, linear);
    (centre + half, centre - half)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The plain bisection `balance` used before: the reference the
    /// safeguarded Newton solve is checked against.
    fn bisection(friction: &Friction, contacts: &[Contact], force: f64) -> f64 {
        let cap: f64 = contacts.iter().map(|c| c.capacity).fold(0.0, f64::max);
        let c_lin = cap.max(MIN_CAPACITY) / RESIDUAL_SPEED;
        let g = |v: f64| -> f64 {
            contacts
                .iter()
                .map(|k| k.capacity * ((k.a * v + k.b) / friction.v_slip).tanh())
                .sum::<f64>()
                + c_lin * v
                - force
        };
        let span = contacts
            .iter()
            .map(|k| (k.b / k.a).abs())
            .fold(0.0, f64::max)
            + (force.abs() + contacts.iter().map(|k| k.capacity).sum::<f64>()) / c_lin
            + friction.v_slip;
        let (mut lo, mut hi) = (-span, span);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if g(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
            if hi - lo <= 1e-12 * friction.v_slip {
                break;
            }
        }
        0.5 * (lo + hi)
    }

    proptest! {
        /// Rows of any load, extension rates from creeping to far past
        /// `v_slip`, walls, and forces inside and beyond friction: the
        /// Newton solve lands where the bisection does.
        #[test]
        fn newton_agrees_with_bisection(
            front in 0.0f64..5e-3,
            rear in 0.0f64..5e-3,
            half in -1e-1f64..1e-1,
            wall in prop::option::of(0.0f64..1e-2),
            force in -2e-2f64..2e-2,
        ) {
            let mut contacts = vec![
                Contact { capacity: F.mu * front, a: 1.0, b: half },
                Contact { capacity: F.mu * rear, a: 1.0, b: -half },
            ];
            contacts.extend(wall.map(|capacity| Contact { capacity, a: 1.0, b: 0.0 }));
            let want = bisection(&F, &contacts, force);
            let got = balance(&F, &contacts, force);
            prop_assert!(
                (got - want).abs() <= 1e-9 * F.v_slip + 1e-12 * want.abs(),
                "newton {got} bisection {want}"
            );
        }
    }

    const F: Friction = Friction {
        mu: 0.4,
        v_slip: 5e-5,
    };

    #[test]
    fn torque_shifts_the_load_and_lifts_a_row() {
        let w = 4.9e-3;
        let level = support(w, 0.0, 0.0146);
        assert_eq!(level.front, level.rear);
        let tipped = support(w, 1e-5, 0.0146);
        assert!(tipped.front < tipped.rear && tipped.front > 0.0);
        let lifted = support(w, 1e-3, 0.0146);
        assert_eq!((lifted.front, lifted.rear), (0.0, w));
        let other = support(w, -1e-3, 0.0146);
        assert_eq!((other.front, other.rear), (w, 0.0));
    }

    #[test]
    fn the_lighter_row_slides_and_the_heavier_holds() {
        let ext = 1e-2;
        let (vf, vr) = row_velocities(&F, support(1.0, 0.0, 1.0), ext, 0.0, None);
        // Equal loads: symmetric, the centre stays.
        assert!((vf + vr).abs() < 1e-9, "{vf} {vr}");
        let (vf, vr) = row_velocities(&F, support(1.0, 0.2, 1.0), ext, 0.0, None);
        // Front lighter (0.3 N vs 0.7 N): it does most of the sliding.
        assert!(vf > 0.9 * ext && vr.abs() < 0.1 * ext, "{vf} {vr}");
        let (vf, vr) = row_velocities(&F, support(1.0, -0.2, 1.0), -ext, 0.0, None);
        assert!(vf.abs() < 0.1 * ext && vr > 0.9 * ext, "{vf} {vr}");
    }

    #[test]
    fn a_force_beyond_friction_slides_the_sheet() {
        let c = [Contact {
            capacity: 0.4,
            a: 1.0,
            b: 0.0,
        }];
        assert!(balance(&F, &c, 0.2).abs() < F.v_slip);
        let v = balance(&F, &c, 0.5);
        assert!(v > 10.0 * F.v_slip && v.is_finite());
        assert!(balance(&F, &[], 0.0).abs() < 1e-12);
    }
}
