//! Demonstration 3, rigid rotation in State [1], through the full path:
//! scene `rotate` (a YS robot that starts closed) under
//! `examples/rotate.toml`, offline with `hil-sim run` and over the serial
//! path with `helmsman run`. The script switches the robot to [1], then
//! the study's 10 mT fields (Bx = -10, By = -10, Bx = +10, By = +10 mT, 1 s
//! each) must turn it a full turn, a quarter turn per field, while it stays
//! in [1].

mod common;
mod demo_common;

use demo_common::Outcome;

/// End of the switching ramp and of the zero-field pause after it, s.
const RAMP_END_S: f64 = 0.625;
const TURN_START_S: f64 = 1.125;
/// Length of each 10 mT field of the turn, s.
const FIELD_S: f64 = 1.0;

fn check(o: &Outcome, path: &str) {
    assert_eq!(o.value("m0_state", 0.0), 0.0, "{path}: starts closed");
    // The script's ramp switches it, once, and nothing switches it back.
    assert_eq!(o.switches.len(), 1, "{path}: {:?}", o.switches);
    let s = &o.switches[0];
    assert!(
        (s.from, s.to) == (0, 1) && s.t < RAMP_END_S + 0.15,
        "{path}: {s:?}"
    );
    let end = TURN_START_S + 4.0 * FIELD_S;
    let (ts, state) = (o.times(), o.trajectory.f64s("m0_state"));
    for (t, v) in ts.iter().zip(&state) {
        if (RAMP_END_S + 0.15..=end).contains(t) {
            assert_eq!(*v, 1.0, "{path}: left State [1] at {t} s");
        }
    }
    // Switching does not turn it.
    let psi0 = o.value("m0_psi_deg", TURN_START_S);
    assert!(
        o.delta("m0_psi_deg", 0.0, TURN_START_S).abs() < 1.0,
        "{path}: turned while switching"
    );
    // A quarter turn counter-clockwise per field, continuously.
    let mut quarters = Vec::new();
    for k in 1..=4 {
        let psi = o.value("m0_psi_deg", TURN_START_S + k as f64 * FIELD_S) - psi0;
        quarters.push(psi);
        let want = 90.0 * k as f64;
        assert!(
            (psi - want).abs() < 5.0,
            "{path}: after field {k} turned {psi} deg, want {want}"
        );
    }
    let turned = quarters[3];
    assert!(
        (355.0..=365.0).contains(&turned),
        "{path}: a full turn, turned {turned} deg"
    );
    // Rigid rotation: the centre stays where it was.
    let moved = o
        .delta("m0_x_mm", 0.0, end)
        .hypot(o.delta("m0_y_mm", 0.0, end));
    assert!(moved < 1.0, "{path}: the centre moved {moved} mm");
    o.stays_in_the_workspace_and_the_limits(1);
    eprintln!(
        "{path}: switched at {:+.2} mT; turned {:.1} deg in State [1] ({quarters:.1?} after each field); centre moved {moved:.3} mm",
        s.b_axis_mt, turned
    );
}

#[test]
fn a_full_turn_in_state_one_offline() {
    let o = Outcome::offline("rotate");
    check(&o, "hil-sim run");
    for png in ["trajectory.png", "heading.png", "switching.png"] {
        assert!(o.dir.join(png).exists(), "{png} was not drawn");
    }
}

#[test]
fn a_full_turn_in_state_one_through_the_serial_path() {
    check(&Outcome::served("rotate"), "helmsman run");
}
