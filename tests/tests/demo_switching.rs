//! Demonstration 1, bistable switching, through the full path: a YS and an
//! XS unit (scene `switching`) under `examples/switching.toml`, offline with
//! `hil-sim run` and over the serial path with `helmsman run`.
//!
//! Each unit must switch [0] -> [1] under its own axis's ramp, hold at zero
//! field, switch back under the negative ramp, and ignore the other axis;
//! the field it switched at is the one `switches.csv` reports, which must
//! lie between the model's slow-ramp threshold (`hil-sim threshold`) and
//! the ramp's peak.

mod common;
mod demo_common;

use demo_common::{thresholds_mt, Outcome};

/// The script's ramps: (module, axis column, start s, end s, peak mT).
/// YS (module 0) on By at 40 mT/s to the y limit of 25 mT, XS (module 1)
/// on Bx 0 -> 30 mT in 0.75 s; 1.5 s of zero field after each.
const RAMPS: [(usize, &str, f64, f64, f64); 4] = [
    (0, "by_mt", 0.0, 0.625, 25.0),
    (0, "by_mt", 2.125, 2.75, -25.0),
    (1, "bx_mt", 4.25, 5.0, 30.0),
    (1, "bx_mt", 6.5, 7.25, -30.0),
];

/// How long after a ramp's end a switch still counts as the ramp's: the
/// coils' lag (time constants of 29-54 ms) and the field's fall at the
/// 500 mT/s slew limit.
const LAG_S: f64 = 0.15;

fn check(o: &Outcome, path: &str) {
    let (forward, back) = thresholds_mt();
    // The script does what its comments say: each ramp reaches its peak on
    // its own axis (less the coil's lag).
    for &(_, axis, a, b, peak) in &RAMPS {
        let felt = o.peak(axis, a, b + LAG_S);
        assert!(
            felt > 0.95 * peak.abs() && felt <= peak.abs() + 1e-9,
            "{path}: {axis} peaked at {felt} mT during the ramp to {peak}"
        );
    }
    assert_eq!(
        o.state_sequence(2),
        ["00", "10", "00", "01", "00"],
        "{path}: states [ys xs] over the run"
    );
    // The holds at zero field: each state as of the end of its hold.
    let state = |t: f64| (o.value("m0_state", t), o.value("m1_state", t));
    assert_eq!(state(2.1), (1.0, 0.0), "{path}: YS holds [1] at 0 mT");
    assert_eq!(state(4.2), (0.0, 0.0), "{path}: YS holds [0] at 0 mT");
    assert_eq!(state(6.4), (0.0, 1.0), "{path}: XS holds [1] at 0 mT");
    assert_eq!(state(8.7), (0.0, 0.0), "{path}: XS holds [0] at 0 mT");
    // Exactly one switch per ramp, of the unit that ramp is for, during it.
    assert_eq!(o.switches.len(), 4, "{path}: {:?}", o.switches);
    for (s, &(module, _, a, b, peak)) in o.switches.iter().zip(&RAMPS) {
        assert_eq!(s.module, module, "{path}: {s:?}");
        let (from, to) = if peak > 0.0 { (0, 1) } else { (1, 0) };
        assert_eq!((s.from, s.to), (from, to), "{path}: {s:?}");
        assert!(
            s.t > a && s.t < b + LAG_S,
            "{path}: {s:?} outside its ramp {a}-{b} s"
        );
        let axis = if module == 0 { "body +Y" } else { "body +X" };
        assert_eq!(s.axis, axis, "{path}: {s:?}");
        // Physically consistent: not before the slow-ramp fold, and before
        // the ramp's peak.
        let threshold = if peak > 0.0 { forward } else { -back };
        assert!(
            (s.threshold_mt - threshold).abs() < 1e-6,
            "{path}: {s:?} against hil-sim threshold {threshold}"
        );
        assert!(
            s.b_axis_mt.abs() >= threshold.abs() && s.b_axis_mt.abs() < peak.abs(),
            "{path}: {s:?}: switched at {} mT, slow-ramp threshold {threshold} mT, peak {peak} mT",
            s.b_axis_mt
        );
        assert_eq!(s.b_axis_mt.signum(), peak.signum(), "{path}: {s:?}");
        // The reported switching field, at the figures docs/robot-model.md
        // gives (+16.5 mT forward, -23.9 mT back, on either unit).
        let documented = if peak > 0.0 { 16.53 } else { -23.87 };
        assert!(
            (s.b_axis_mt - documented).abs() < 0.3,
            "{path}: {s:?}: switched at {} mT, documented {documented} mT",
            s.b_axis_mt
        );
        eprintln!(
            "{path}: module {} [{}] -> [{}] at {:.3} s under {:+.2} mT along {} (slow-ramp threshold {:+.2} mT)",
            s.module, s.from, s.to, s.t, s.b_axis_mt, s.axis, threshold
        );
    }
    // The units switch in place: neither moves nor turns. (An open unit
    // under the back ramp is antiparallel to the field, an unstable
    // equilibrium: the y coil's residual current, nanotesla-small, turns
    // the XS unit by a few hundredths of a degree before it snaps shut.)
    for i in 0..2 {
        for (c, tolerance) in [("x_mm", 1e-6), ("y_mm", 1e-6), ("psi_deg", 1.0)] {
            let col = format!("m{i}_{c}");
            let d = o.delta(&col, 0.0, 8.7);
            assert!(d.abs() < tolerance, "{path}: {col} changed by {d}");
        }
    }
    o.stays_in_the_workspace_and_the_limits(2);
}

#[test]
fn each_unit_switches_under_its_own_axis_offline() {
    let o = Outcome::offline("switching");
    check(&o, "hil-sim run");
    // The run prints each switch with its field.
    let printed: Vec<&str> = o
        .stdout
        .lines()
        .filter(|l| l.starts_with("switch: "))
        .collect();
    assert_eq!(printed.len(), 4, "{}", o.stdout);
    assert!(
        printed[0].starts_with("switch: m0 ys [0] -> [1]")
            && printed[0].contains(&format!("{:+.2} mT along body +Y", o.switches[0].b_axis_mt)),
        "{}",
        printed[0]
    );
    for png in ["trajectory.png", "switching.png", "states.png"] {
        assert!(o.dir.join(png).exists(), "{png} was not drawn");
    }
}

#[test]
fn each_unit_switches_under_its_own_axis_through_the_serial_path() {
    check(&Outcome::served("switching"), "helmsman run");
}
