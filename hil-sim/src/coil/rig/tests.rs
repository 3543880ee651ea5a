//! Tests of the rig's field models against independent computations.

use super::*;
use crate::coil::vec3::{cross, dot};
use crate::coil::MU0;
use core::f64::consts::PI;
use helmsman_protocol::limits::FIELD_LIMIT_MT;

/// Biot-Savart by the periodic trapezoid rule around every circular coil:
/// `B = μ0 I / 4π ∮ dl × (p - l) / |p - l|³`. Shares nothing with the
/// elliptic-integral code but the geometry of the pair. For a point at
/// distance `d` from the wire the error falls like `exp(-n d / a)`.
fn quadrature_circular(pair: &Pair, current: f64, p: [f64; 3], n: usize) -> [f64; 3] {
    let Shape::Circular { radius_m: a } = pair.shape else {
        panic!("circular pair expected");
    };
    let normal = pair.normal();
    // u × v = normal, so increasing t circulates counter-clockwise.
    let u = [normal[1], normal[2], normal[0]];
    let v = cross(normal, u);
    let ampere_turns = current * f64::from(pair.turns);
    let h = 2.0 * PI / n as f64;
    let mut b = [0.0; 3];
    for c in pair.coil_centers_m() {
        for k in 0..n {
            let t = k as f64 * h;
            let (s, co) = t.sin_cos();
            let l = add(c, add(scale(u, a * co), scale(v, a * s)));
            let dl = add(scale(u, -a * s * h), scale(v, a * co * h));
            let r = sub(p, l);
            let r3 = dot(r, r).powf(1.5);
            b = add(b, scale(cross(dl, r), 1.0 / r3));
        }
    }
    scale(b, MU0 * ampere_turns / (4.0 * PI))
}

/// Biot-Savart by composite Gauss-Legendre quadrature (5 points per panel)
/// along every straight side of a rectangular pair.
fn quadrature_rectangular(pair: &Pair, current: f64, p: [f64; 3], panels: usize) -> [f64; 3] {
    let Shape::Rectangular { width_m, height_m } = pair.shape else {
        panic!("rectangular pair expected");
    };
    const X: [f64; 5] = [
        0.0,
        -0.538_469_310_105_683_1,
        0.538_469_310_105_683_1,
        -0.906_179_845_938_664,
        0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.568_888_888_888_888_9,
        0.478_628_670_499_366_5,
        0.478_628_670_499_366_5,
        0.236_926_885_056_189_1,
        0.236_926_885_056_189_1,
    ];
    let ampere_turns = current * f64::from(pair.turns);
    let mut b = [0.0; 3];
    for c in pair.coil_centers_m() {
        let corners = pair.rectangle_corners(c, width_m, height_m);
        for i in 0..4 {
            let (a0, a1) = (corners[i], corners[(i + 1) % 4]);
            let seg = sub(a1, a0);
            let hp = 1.0 / panels as f64;
            for j in 0..panels {
                for (x, w) in X.iter().zip(W) {
                    let s = (j as f64 + 0.5 * (x + 1.0)) * hp;
                    let l = add(a0, scale(seg, s));
                    let r = sub(p, l);
                    let r3 = dot(r, r).powf(1.5);
                    b = add(b, scale(cross(seg, r), 0.5 * hp * w / r3));
                }
            }
        }
    }
    scale(b, MU0 * ampere_turns / (4.0 * PI))
}

/// Points filling the workspace: a 5 x 5 x 5 grid (corners, faces, centre
/// included) plus points on and a hair off each pair's axis.
fn workspace_points() -> Vec<[f64; 3]> {
    let mut pts = Vec::new();
    let n = 5;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let f = |m: usize, w: f64| w * (m as f64 / (n - 1) as f64 - 0.5);
                pts.push([
                    f(i, WORKSPACE_M[0]),
                    f(j, WORKSPACE_M[1]),
                    f(k, WORKSPACE_M[2]),
                ]);
            }
        }
    }
    for &off in &[0.0, 1e-12] {
        pts.push([0.037, off, 0.0]);
        pts.push([off, -0.023, off]);
        pts.push([off, 0.0, 0.015]);
    }
    pts
}

fn rel_err(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm(sub(a, b)) / norm(b)
}

#[test]
fn exact_model_agrees_with_biot_savart_quadrature_in_the_workspace() {
    let rig = Rig::default();
    let currents = [7.0, -3.0, 2.5];
    for p in workspace_points() {
        let want = Axis::ALL.iter().fold([0.0; 3], |acc, &a| {
            let i = a.index();
            add(acc, quadrature_circular(rig.pair(a), currents[i], p, 1024))
        });
        let got = rig.field_t(currents, p, FieldModel::Exact);
        let e = rel_err(got, want);
        assert!(e < 1e-9, "at {p:?}: {got:?} vs {want:?} ({e:e})");
    }
}

#[test]
fn each_component_is_accurate_near_each_axis() {
    // Vector agreement could hide a wrong tiny radial component; check
    // every component of one pair against quadrature, relative to itself.
    let rig = Rig::default();
    let pair = rig.pair(Axis::Z);
    for &r in &[1e-12, 1e-9, 1e-6, 1e-3] {
        let p = [r, 0.0, 0.012];
        let got = pair.field_t(1.0, p);
        let want = quadrature_circular(pair, 1.0, p, 1024);
        assert!((got[2] - want[2]).abs() < 1e-12 * want[2].abs());
        // Radial field grows linearly off the axis; quadrature sums terms of
        // size |B| to get it, so compare at the level quadrature resolves.
        assert!((got[0] - want[0]).abs() < 1e-13 * want[2].abs() + 1e-9 * want[0].abs());
        assert_eq!(got[1], 0.0);
        assert!(
            got[0] > 0.0,
            "z-pair radial field above the centre points outward"
        );
    }
}

#[test]
fn rectangular_pairs_agree_with_quadrature() {
    let mut axes = *Rig::default().axes();
    for (pair, (w, h)) in axes
        .iter_mut()
        .zip([(0.32, 0.22), (0.36, 0.25), (0.40, 0.30)])
    {
        pair.shape = Shape::Rectangular {
            width_m: w,
            height_m: h,
        };
        // The optimum spacing of a square pair is 0.5445 of its side.
        pair.spacing_m = 0.5445 * w.min(h);
    }
    let rig = Rig::new(axes).unwrap();
    let currents = [1.0, 2.0, -1.5];
    for p in workspace_points().into_iter().step_by(7) {
        let want = Axis::ALL.iter().fold([0.0; 3], |acc, &a| {
            add(
                acc,
                quadrature_rectangular(rig.pair(a), currents[a.index()], p, 64),
            )
        });
        let got = rig.field_t(currents, p, FieldModel::Exact);
        assert!(rel_err(got, want) < 1e-9, "at {p:?}");
    }
    // And the field at each centre points along its own axis.
    for a in Axis::ALL {
        let mut c = [0.0; 3];
        c[a.index()] = 1.0;
        let b = rig.pair(a).field_t(1.0, [0.0; 3]);
        assert!(rel_err(b, scale(c, dot(b, c))) < 1e-12 && dot(b, c) > 0.0);
    }
}

#[test]
fn square_pair_centre_formula() {
    // physics.md §1: B0 = 4 μ0 N I / (π a (1 + g²) √(2 + g²)), side 2a, g = d / 2a.
    let mut axes = *Rig::default().axes();
    let (side, g) = (0.3, 0.5445);
    axes[0].shape = Shape::Rectangular {
        width_m: side,
        height_m: side,
    };
    axes[0].spacing_m = g * side;
    let pair = Rig::new(axes).unwrap().axes()[0];
    let a = side / 2.0;
    let n = f64::from(pair.turns);
    let want = 4.0 * MU0 * n / (PI * a * (1.0 + g * g) * (2.0 + g * g).sqrt());
    assert!((pair.t_per_a() - want).abs() < 1e-13 * want);
    // "about 1.296 μ0 N I / L"
    assert!((want * side / (MU0 * n) - 1.296).abs() < 1e-3);
}

#[test]
fn helmholtz_centre_formula() {
    // B0 = (4/5)^(3/2) μ0 n I / R for spacing R.
    let rig = Rig::default();
    for (pair, k) in rig.axes().iter().zip(rig.mt_per_a()) {
        let Shape::Circular { radius_m } = pair.shape else {
            panic!("the default rig is circular");
        };
        let want = 0.8f64.powf(1.5) * MU0 * f64::from(pair.turns) / radius_m * 1e3;
        assert!(
            (k - want).abs() < 1e-13 * want,
            "{}: {k} vs {want}",
            pair.axis
        );
    }
}

/// Relative deviation of a unit Helmholtz pair (radius 1, along z) from its
/// centre value at `p`.
fn unit_pair_deviation(p: [f64; 3]) -> f64 {
    let mut axes = *Rig::default().axes();
    axes[2].shape = Shape::Circular { radius_m: 1.0 };
    axes[2].spacing_m = 1.0;
    let pair = axes[2];
    let b0 = pair.field_t(1.0, [0.0; 3]);
    rel_err(pair.field_t(1.0, p), b0)
}

/// Where along `dir` the deviation first reaches `level` (bisection; the
/// deviation grows monotonically out to 0.5 R).
fn reach(dir: [f64; 3], level: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 0.5);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if unit_pair_deviation(scale(dir, mid)) < level {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn uniformity_figures_of_the_physics_brief() {
    // physics.md §1: under 1 % within ~0.31 R on the axis, ~0.38 R radially
    // in the mid-plane; under 0.1 % within ~0.17 R on the axis.
    let axial_1 = reach([0.0, 0.0, 1.0], 0.01);
    let radial_1 = reach([1.0, 0.0, 0.0], 0.01);
    let axial_01 = reach([0.0, 0.0, 1.0], 0.001);
    assert!((axial_1 - 0.31).abs() < 0.01, "axial 1 %: {axial_1}");
    assert!((radial_1 - 0.38).abs() < 0.01, "radial 1 %: {radial_1}");
    assert!((axial_01 - 0.17).abs() < 0.01, "axial 0.1 %: {axial_01}");
    // And the leading term of the axial expansion, 1 - (144/125) (z/R)^4.
    let z: f64 = 0.05;
    let b = |z: f64| {
        let mut axes = *Rig::default().axes();
        axes[2].shape = Shape::Circular { radius_m: 1.0 };
        axes[2].spacing_m = 1.0;
        axes[2].field_t(1.0, [0.0, 0.0, z])[2]
    };
    let got = 1.0 - b(z) / b(0.0);
    let want = 144.0 / 125.0 * z.powi(4);
    assert!((got - want).abs() < 0.01 * want, "{got} vs {want}");
}

#[test]
fn default_rig_uniformity_over_the_workspace() {
    // The figures docs/rig.md quotes, over a 9^3 grid of the whole workspace
    // and of its central half (60 x 40 x 20 mm).
    let rig = Rig::default();
    let half = WORKSPACE_M.map(|w| w / 2.0);
    let full = Axis::ALL.map(|a| rig.worst_deviation(a, WORKSPACE_M, 9));
    let central = Axis::ALL.map(|a| rig.worst_deviation(a, half, 9));
    assert!(
        full[0] < 0.011 && full[1] < 0.052 && full[2] < 0.003,
        "{full:?}"
    );
    assert!(central.iter().all(|&d| d < 0.004), "{central:?}");
    // The y pair, innermost and smallest, is the least uniform: the
    // workspace's x ends lie 0.44 of its radius off its axis.
    assert!(full[1] > full[0] && full[1] > full[2]);
}

#[test]
fn symmetries_of_a_pair() {
    let rig = Rig::default();
    let x = rig.pair(Axis::X);
    let p = [0.031, -0.017, 0.011];
    let b = x.field_t(2.0, p);
    // Mirror through the mid-plane: axial component even, transverse odd.
    let m = x.field_t(2.0, [-p[0], p[1], p[2]]);
    assert!((m[0] - b[0]).abs() < 1e-14 * norm(b));
    assert!((m[1] + b[1]).abs() < 1e-14 * norm(b));
    assert!((m[2] + b[2]).abs() < 1e-14 * norm(b));
    // Rotation about the axis by 90 degrees rotates the field with it.
    let r = x.field_t(2.0, [p[0], -p[2], p[1]]);
    assert!((r[0] - b[0]).abs() < 1e-14 * norm(b));
    assert!((r[1] + b[2]).abs() < 1e-14 * norm(b));
    assert!((r[2] - b[1]).abs() < 1e-14 * norm(b));
    // Reversing the current reverses the field; zero current gives none.
    let n = x.field_t(-2.0, p);
    assert!(rel_err(scale(n, -1.0), b) < 1e-15);
    assert_eq!(x.field_t(0.0, p), [0.0; 3]);
}

#[test]
fn uniform_model_is_the_centre_value_everywhere() {
    let rig = Rig::default();
    let currents = [3.0, -2.0, 1.0];
    let centre = rig.field_t(currents, [0.0; 3], FieldModel::Exact);
    for p in [[0.0; 3], [0.06, 0.04, 0.02], [1.0, -2.0, 3.0]] {
        let u = rig.field_t(currents, p, FieldModel::Uniform);
        assert!(rel_err(u, centre) < 1e-14);
    }
    let k = rig.mt_per_a();
    let u = rig.field_t([1.0, 0.0, 0.0], [0.0; 3], FieldModel::Uniform);
    assert_eq!(u, [k[0] * 1e-3, 0.0, 0.0]);
}

#[test]
fn default_rig_reaches_every_limit_with_voltage_headroom() {
    let rig = Rig::default();
    for (pair, limit_mt) in rig.axes().iter().zip(FIELD_LIMIT_MT) {
        let i = pair.current_for_mt(f64::from(limit_mt));
        let v_hold = i * pair.r_ohm;
        // 40 % of the supply left for forcing edges (L dI/dt).
        assert!(v_hold < 0.6 * pair.v_supply_v, "{}: {v_hold} V", pair.axis);
        // A 30 A drive suffices.
        assert!(i < 30.0, "{}: {i} A", pair.axis);
        // From rest to the limit at full voltage within 60 ms.
        let t = -pair.tau_s() * (1.0 - v_hold / pair.v_supply_v).ln();
        assert!(t < 0.060, "{}: {t} s", pair.axis);
    }
}

#[test]
fn windings_clear_the_workspace_and_each_other() {
    // Each winding occupies a square section of side c around its filament.
    // Sample the section's corners and edges of every coil and require:
    // outside the workspace box, and no two pairs' sections overlapping
    // (each section is inside the disc of radius c/√2 around its filament,
    // so filament distance > (c1 + c2)/√2 is sufficient).
    let rig = Rig::default();
    let ring = |d: &Design, m: usize| -> Vec<[f64; 3]> {
        let pair = rig.pair(d.axis);
        let n = pair.normal();
        let u = [n[1], n[2], n[0]];
        let v = cross(n, u);
        let mut pts = Vec::new();
        for c in pair.coil_centers_m() {
            for k in 0..m {
                let t = 2.0 * PI * k as f64 / m as f64;
                let radial = add(scale(u, t.cos()), scale(v, t.sin()));
                pts.push(add(c, scale(radial, d.radius_m)));
            }
        }
        pts
    };
    for (i, d1) in DEFAULT_DESIGN.iter().enumerate() {
        let c1 = d1.winding.section_side_m();
        // The section's nearest point to the box is at most c/√2 closer
        // than the filament.
        for p in ring(d1, 720) {
            let outside = (0..3)
                .map(|k| (p[k].abs() - WORKSPACE_M[k] / 2.0).max(0.0))
                .map(|e| e * e)
                .sum::<f64>()
                .sqrt();
            assert!(
                outside > c1 / 2f64.sqrt(),
                "{} winding enters the workspace",
                d1.axis
            );
        }
        for d2 in &DEFAULT_DESIGN[i + 1..] {
            let c2 = d2.winding.section_side_m();
            let r2 = ring(d2, 720);
            let min = ring(d1, 720)
                .iter()
                .flat_map(|p| r2.iter().map(move |q| norm(sub(*p, *q))))
                .fold(f64::INFINITY, f64::min);
            assert!(
                min > (c1 + c2) / 2f64.sqrt(),
                "{} and {} windings overlap: {min} m",
                d1.axis,
                d2.axis
            );
        }
    }
}

#[test]
fn rig_rejects_bad_pairs() {
    let mut axes = *Rig::default().axes();
    axes.swap(0, 1);
    assert!(matches!(
        Rig::new(axes),
        Err(PairError::AxisOrder { index: 0, .. })
    ));
    let mut axes = *Rig::default().axes();
    axes[2].r_ohm = 0.0;
    assert!(matches!(
        Rig::new(axes),
        Err(PairError::NotPositive {
            what: "resistance",
            ..
        })
    ));
    let mut axes = *Rig::default().axes();
    axes[1].turns = 0;
    assert_eq!(Rig::new(axes), Err(PairError::NoTurns(Axis::Y)));
}

#[test]
fn fields_at_the_limits_are_finite_everywhere_near_the_rig() {
    let rig = Rig::default();
    let i = rig.currents_for_mt(FIELD_LIMIT_MT.map(f64::from));
    for p in [
        [0.0; 3],
        [0.5, 0.5, 0.5],
        [1e3, 0.0, 0.0],
        [0.0, 0.0675, 0.135],
    ] {
        let b = rig.field_t(i, p, FieldModel::Exact);
        assert!(b.iter().all(|c| c.is_finite()), "at {p:?}");
    }
    let b = rig.field_t(i, [0.0; 3], FieldModel::Exact);
    for k in 0..3 {
        assert!((b[k] * 1e3 - f64::from(FIELD_LIMIT_MT[k])).abs() < 1e-9);
    }
}

#[test]
fn filament_stands_for_the_winding_section_to_about_a_tenth_of_a_percent() {
    // Spread each coil's turns over its square section (10 x 10 filaments)
    // and compare the centre field with the single-filament model.
    use crate::coil::circular::field_rz;
    for d in &DEFAULT_DESIGN {
        let (a, c, m) = (d.radius_m, d.winding.section_side_m(), 10);
        let h = c / m as f64;
        let mut spread = 0.0;
        for i in 0..m {
            for j in 0..m {
                let r = a + (i as f64 + 0.5) * h - c / 2.0;
                let dz = (j as f64 + 0.5) * h - c / 2.0;
                for s in [1.0, -1.0] {
                    spread += field_rz(r, 1.0, 0.0, s * (a / 2.0 + dz)).1;
                }
            }
        }
        spread /= (m * m) as f64;
        let filament = 2.0 * field_rz(a, 1.0, 0.0, a / 2.0).1;
        let shift = spread / filament - 1.0;
        assert!(shift.abs() < 2e-3 && shift != 0.0, "{}: {shift}", d.axis);
    }
}

#[test]
fn the_field_per_ampere_combines_to_the_field() {
    let rig = Rig::default();
    let i = [1.7, -0.4, 2.9];
    for model in [FieldModel::Uniform, FieldModel::Exact] {
        for p in [[0.0; 3], [0.03, -0.02, 0.01]] {
            let u = rig.per_amp(p, model);
            let want = rig.field_t(i, p, model);
            for k in 0..3 {
                let got: f64 = (0..3).map(|a| u[a][k] * i[a]).sum();
                assert!(
                    (got - want[k]).abs() <= 1e-15 + 1e-12 * want[k].abs(),
                    "{model:?} {p:?}"
                );
            }
        }
    }
}
