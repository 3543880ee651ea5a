//! Demonstration 8, two-module logic, through the full path: scene `logic`
//! (a YS module on the right, digit i; an XS module on the left, digit j)
//! under `examples/logic.toml`, offline with `hil-sim run` and over the
//! serial path with `helmsman run`.
//!
//! +By 24 mT, +Bx 28 mT, -By 24 mT, -Bx 28 mT (1.5 s each, then 0.5 s off)
//! must take the global state [ij] through [00] -> [10] -> [11] -> [01] ->
//! [00], one module switching per step and nothing else.

mod common;
mod demo_common;

use demo_common::Outcome;

/// Each step: when its field comes on, when it goes off, which module it
/// switches (from, to), and the global state [ij] after it.
const STEPS: [(f64, f64, usize, (u8, u8), (f64, f64)); 4] = [
    (0.0, 1.5, 0, (0, 1), (1.0, 0.0)),
    (2.0, 3.5, 1, (0, 1), (1.0, 1.0)),
    (4.0, 5.5, 0, (1, 0), (0.0, 1.0)),
    (6.0, 7.5, 1, (1, 0), (0.0, 0.0)),
];

fn check(o: &Outcome, path: &str) {
    let state = |t: f64| (o.value("m0_state", t), o.value("m1_state", t));
    assert_eq!(state(0.0), (0.0, 0.0), "{path}: starts in [00]");
    // The state at the end of each field and at the end of the pause after
    // it (10 ms before each end: the samples are 10 ms apart).
    for &(_, off, _, _, want) in &STEPS {
        assert_eq!(
            state(off - 0.01),
            want,
            "{path}: at the end of the field ending at {off} s"
        );
        assert_eq!(
            state(off + 0.49),
            want,
            "{path}: after the pause ending at {} s",
            off + 0.5
        );
    }
    // No state in between: the run goes through exactly these.
    assert_eq!(
        o.state_sequence(2),
        ["00", "10", "11", "01", "00"],
        "{path}: global states [ij]"
    );
    // One switch per step, of its module, while its field is on (or within
    // the coils' fall after it).
    assert_eq!(o.switches.len(), 4, "{path}: {:?}", o.switches);
    for (s, &(on, off, module, (from, to), _)) in o.switches.iter().zip(&STEPS) {
        assert_eq!(
            (s.module, s.from, s.to),
            (module, from, to),
            "{path}: {s:?}"
        );
        assert!(s.t > on && s.t < off + 0.1, "{path}: {s:?}");
        eprintln!(
            "{path}: module {} [{}] -> [{}] at {:.3} s under {:+.2} mT along {}",
            s.module, s.from, s.to, s.t, s.b_axis_mt, s.axis
        );
    }
    o.stays_in_the_workspace_and_the_limits(2);
}

#[test]
fn the_global_state_steps_through_the_logic_sequence_offline() {
    let o = Outcome::offline("logic");
    check(&o, "hil-sim run");
    assert!(
        o.dir.join("states.png").exists(),
        "states.png was not drawn"
    );
}

#[test]
fn the_global_state_steps_through_the_logic_sequence_through_the_serial_path() {
    check(&Outcome::served("logic"), "helmsman run");
}
