//! The cost of one whole `Device::tick`: waveform engine, limiter, current
//! loop and supervisor, as the board's control loop calls it.

use core::hint::black_box;

use helmsman_firmware::{Config, Device, Identity};
use helmsman_protocol::{frame, HostMessage, State, Waveform, MAX_FRAME_LEN};

use crate::counter::Counter;

/// Program capacity of the measured device. It does not change the cost of
/// a tick (the store is not walked per tick), only the RAM it takes.
const CAPACITY: usize = 16;

/// Ticks run before measuring, so the limiter's slew from zero to the
/// waveforms (10 mT at 500 mT/s is 200 ticks) is over and the tick is in
/// its steady state.
const WARM_UP: u64 = 1000;

/// Ticks in each of the two measured runs: warm-up and both runs stay
/// within the link watchdog's 5000 ticks (500 ms at 10 kHz) after the
/// frame that set the waveforms, so it does not trip.
pub const TICKS: u64 = 2000;

/// A scene of the measurement.
#[derive(Clone, Copy)]
pub enum Scene {
    /// No waveforms: zero output.
    Idle,
    /// `SetWaveforms` with two sines and a square, as in the host bench
    /// (`firmware/benches/sine.rs`).
    SinesAndSquare,
    /// `SetWaveforms` with three sines a quarter turn apart.
    ThreeSines,
}

impl Scene {
    /// Every scene, in the order of the report.
    pub const ALL: [Scene; 3] = [Scene::Idle, Scene::SinesAndSquare, Scene::ThreeSines];

    /// A short name for the report.
    pub const fn name(self) -> &'static str {
        match self {
            Scene::Idle => "idle",
            Scene::SinesAndSquare => "sine, sine, square",
            Scene::ThreeSines => "three sines",
        }
    }

    /// The state the device must be in after the run.
    pub const fn expected_state(self) -> State {
        match self {
            Scene::Idle => State::Idle,
            Scene::SinesAndSquare | Scene::ThreeSines => State::Holding,
        }
    }

    fn waveforms(self) -> Option<[Waveform; 3]> {
        match self {
            Scene::Idle => None,
            Scene::SinesAndSquare => Some([
                Waveform::sine(10.0, 2.0, 0.0),
                Waveform::sine(10.0, 2.0, 90.0),
                Waveform::square(5.0, 2.0, 0.0),
            ]),
            Scene::ThreeSines => Some([
                Waveform::sine(10.0, 2.0, 0.0),
                Waveform::sine(10.0, 2.0, 90.0),
                Waveform::sine(10.0, 2.0, 180.0),
            ]),
        }
    }
}

/// One scene's result.
pub struct TickCost {
    /// Tenths of an instruction per tick, the loop's few instructions
    /// (feeding the current back, storing the output) included.
    pub per_tick: u64,
    /// The cheapest and the dearest single tick of a second run of
    /// [`TICKS`], in tenths, each to within one SysTick count (5
    /// instructions with the clock `Counter` sets).
    pub range: (u64, u64),
    /// The device's state after the run, to show it played what was asked
    /// (a fault would make the tick cheaper and the number wrong).
    pub state: State,
}

/// Measures [`TICKS`] ticks of `scene` on a fresh device.
pub fn cost(counter: &mut Counter, scene: Scene) -> TickCost {
    let identity = Identity {
        firmware: "helmsman-cycles",
        version: env!("CARGO_PKG_VERSION"),
        capabilities: 0,
    };
    let mut device = Device::<CAPACITY>::new(Config::default(), identity);
    if let Some(axes) = scene.waveforms() {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let Ok(n) = frame::encode(1, &HostMessage::SetWaveforms { axes }, &mut buf) else {
            panic!("SetWaveforms does not fit a frame");
        };
        device.receive(0, &buf[..n]);
    }
    // The coils follow their setpoint exactly (one tick late), so the
    // current loop and the tracking check see a coil that keeps up.
    let mut now = 0;
    let mut measured = [0.0f32; 3];
    let step = |device: &mut Device<CAPACITY>, now: &mut u64, measured: &mut [f32; 3]| {
        *now += 1;
        let out = device.tick(*now, *measured);
        *measured = black_box(out).current_ref_a;
    };
    for _ in 0..WARM_UP {
        step(&mut device, &mut now, &mut measured);
    }
    let empty = counter.counts(|| ());
    let counts = counter.counts(|| {
        for _ in 0..TICKS {
            step(&mut device, &mut now, &mut measured);
        }
    });
    let per_tick = (counter.tenths(counts.saturating_sub(empty)) + TICKS / 2) / TICKS;
    // Each tick on its own, for the spread: a control loop's budget is set
    // by its dearest tick, not by the mean.
    let mut range = (u64::MAX, 0);
    for _ in 0..TICKS {
        let one = counter.counts(|| step(&mut device, &mut now, &mut measured));
        let tenths = counter.tenths(one.saturating_sub(empty));
        range = (range.0.min(tenths), range.1.max(tenths));
    }
    TickCost {
        per_tick,
        range,
        state: device.state(),
    }
}
