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

/// One step of the script: its field is on from `on` to `off` (s), then
/// off for 0.5 s.
struct Step {
    on: f64,
    off: f64,
    /// The module it switches, and from which state to which.
    module: usize,
    switch: (u8, u8),
    /// The global state [ij] after it (module 0, module 1).
    after: (f64, f64),
}

const STEPS: [Step; 4] = [
    Step {
        on: 0.0,
        off: 1.5,
        module: 0,
        switch: (0, 1),
        after: (1.0, 0.0),
    },
    Step {
        on: 2.0,
        off: 3.5,
        module: 1,
        switch: (0, 1),
        after: (1.0, 1.0),
    },
    Step {
        on: 4.0,
        off: 5.5,
        module: 0,
        switch: (1, 0),
        after: (0.0, 1.0),
    },
    Step {
        on: 6.0,
        off: 7.5,
        module: 1,
        switch: (1, 0),
        after: (0.0, 0.0),
    },
];

fn check(o: &Outcome, path: &str) {
    let state = |t: f64| (o.value("m0_state", t), o.value("m1_state", t));
    assert_eq!(state(0.0), (0.0, 0.0), "{path}: starts in [00]");
    // The state at the end of each field and at the end of the pause after
    // it (10 ms before each end: the samples are 10 ms apart).
    for step in &STEPS {
        let (off, want) = (step.off, step.after);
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
    for (s, step) in o.switches.iter().zip(&STEPS) {
        let (from, to) = step.switch;
        assert_eq!(
            (s.module, s.from, s.to),
            (step.module, from, to),
            "{path}: {s:?}"
        );
        assert!(s.t > step.on && s.t < step.off + 0.1, "{path}: {s:?}");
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
