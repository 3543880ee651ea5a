//! Link loss: the host closes the port in the middle of a running program,
//! many times over. Every time, the device's fields must reach zero within
//! its watchdog timeout plus the ramp-down bound of `firmware/README.md`
//! (`watchdog_ms + 1 tick + Config::ramp_down_ticks()`), and a host that
//! opens the port again must find `LinkLost` latched, with the tick it
//! latched on, and zero field.
//!
//! On the simulator the time to zero is read from its own record of every
//! 10 ms (`coils.csv`, written by `hil-sim serve --out`), so it is measured,
//! not inferred. On QEMU nothing is visible while the port is closed; there
//! the latch tick is checked against the watchdog bound and the field found
//! at zero on reconnect. All times are device ticks; the wall clock only
//! paces the trials. A reconnect that reaches the device before its
//! watchdog could expire (a guest slower than the wait assumed) shows
//! nothing either way, so the trial closes the port and waits again.

mod common;

use std::time::Duration;

use anyhow::{ensure, Result};
use helmsman_protocol::{DeviceMessage, Fault, HostMessage, Info, Segment, Start, State, Waveform};
use helmsman_tests::{Backend, Client, Qemu};

/// A long program, so the link is always lost while it runs: a sine on x,
/// constants on y and z, near (not at) the limits.
fn program(trial: u32) -> Vec<Segment> {
    let sign = if trial % 2 == 0 { 1.0 } else { -1.0 };
    vec![Segment {
        duration_us: 60_000_000,
        repeat: 1,
        axes: [
            Waveform::sine(24.0, 2.0, trial as f32 * 37.0 % 360.0),
            Waveform::constant(sign * 20.0),
            Waveform::constant(-sign * 12.0),
        ],
    }]
}

/// Ticks the device takes at most, from the tick a `Status` reply names
/// to zero field: one tick because the reply names the last tick run and
/// the frame counts on the next, the watchdog, one tick to notice, the
/// ramp-down bound.
fn bound_ticks(info: &Info) -> u64 {
    let tick_hz = u64::from(info.tick_hz);
    let watchdog = u64::from(info.watchdog_ms) * tick_hz / 1000;
    let ramp = (0..3)
        .map(|i| info.limits_mt[i] / info.slew_mt_per_s[i])
        .fold(0f32, f32::max);
    1 + watchdog + 1 + (ramp * info.tick_hz as f32).ceil() as u64 + 1
}

/// One trial on a connected client: start the program, let it run for
/// `run_for`, ask for the status (the last frame the device hears), then
/// close the port. Returns the device tick of that last frame and how
/// fast device time ran against the wall clock meanwhile (ticks per second:
/// QEMU's guest clock runs slower than the wall on a loaded machine).
fn start_then_close(mut client: Client, trial: u32, run_for: Duration) -> Result<(u64, f64)> {
    let st = client.status()?;
    if st.fault.is_some() {
        client.command(&HostMessage::ClearFault)?;
    }
    client.upload(trial + 1, &program(trial))?;
    client.command(&HostMessage::Run {
        id: trial + 1,
        start: Start::Now,
    })?;
    let (t0, w0) = (client.status()?.tick, std::time::Instant::now());
    std::thread::sleep(run_for);
    let st = client.status()?;
    let rate = (st.tick - t0) as f64 / w0.elapsed().as_secs_f64();
    ensure!(
        st.state == State::Running,
        "trial {trial}: not running: {st:?}"
    );
    drop(client); // closes the port
    Ok((st.tick, rate))
}

/// What a host that opens the port again finds.
enum Reconnect {
    /// `LinkLost` latched, checked against the bound: the client and the
    /// tick it latched on.
    Latched(Client, u64),
    /// Still running, no fault, and fewer device ticks since the last frame
    /// than twice the bound: the guest may have run slower than the wait
    /// assumed, so that the reconnect's own frames fed the watchdog before
    /// it could expire. Nothing was shown either way; the tick of the reply,
    /// the new last frame, is returned so the trial can close the port and
    /// wait again (longer). At a steady pace a watchdog that never fires
    /// runs past twice the bound on the longer wait and fails there; on a
    /// guest that stays slow it fails when the tries run out.
    Early(Client, u64),
}

/// After the device must have ramped down: reopen and read what it says
/// once it has run the bound's ticks since the last frame.
fn reconnect_and_check(port: &str, trial: u32, last_frame: u64) -> Result<Reconnect> {
    let (mut client, info) = Client::connect(port)?;
    let mut st = client.status()?;
    let allowed = bound_ticks(&info);
    let Some(fault) = st.fault else {
        // The handshake's ticks are not known, only that they came before
        // this reply. A device whose watchdog does not fire is caught here
        // once a wait has let it run twice the bound.
        ensure!(
            st.state == State::Running && st.tick < last_frame + 2 * allowed,
            "trial {trial}: no fault latched, {} ticks after the last frame (bound {allowed}): {st:?}",
            st.tick.saturating_sub(last_frame)
        );
        return Ok(Reconnect::Early(client, st.tick));
    };
    ensure!(
        fault.fault == Fault::LinkLost,
        "trial {trial}: latched {fault:?}"
    );
    // The bound is in device ticks. A guest that ran slower than the pace
    // the wait assumed may be reached before the bound: then ask again
    // until the device has run that long (the wall clock only limits the
    // asking).
    let bound = last_frame + allowed;
    let asked = std::time::Instant::now();
    while st.tick < bound && asked.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
        st = client.status()?;
    }
    ensure!(
        st.tick >= bound,
        "trial {trial}: the device ran only to tick {} of {bound} in 10 s",
        st.tick
    );
    ensure!(
        st.state == State::Faulted && st.setpoint_mt == [0.0; 3],
        "trial {trial}: on reconnect {st:?}, {} ticks after the last frame (bound {})",
        st.tick - last_frame,
        allowed
    );
    let watchdog = u64::from(info.watchdog_ms) * u64::from(info.tick_hz) / 1000;
    ensure!(
        // Fed on the tick after the one the reply names, fired on the
        // first tick more than the timeout after that.
        fault.tick > last_frame && fault.tick <= last_frame + 1 + watchdog + 1,
        "trial {trial}: LinkLost latched on tick {}, {} after the last frame (watchdog {watchdog})",
        fault.tick,
        fault.tick.saturating_sub(last_frame)
    );
    // A field command is refused until the fault is cleared, with the reason.
    let reply = client.request(&HostMessage::SetWaveforms {
        axes: [Waveform::constant(1.0); 3],
    })?;
    ensure!(
        reply
            == DeviceMessage::Nack(helmsman_protocol::NackReason::Faulted {
                fault: Fault::LinkLost
            }),
        "trial {trial}: a field command while latched got {reply:?}"
    );
    Ok(Reconnect::Latched(client, fault.tick))
}

/// Waits with the port closed and reconnects until the device is found
/// latched: an early reconnect (see [`Reconnect::Early`]) closes the port
/// again and waits twice as long, a few times at most. Returns the client,
/// the last frame the latch counts from and the latch tick.
fn wait_for_latch(
    port: &str,
    info: &Info,
    trial: u32,
    mut last: u64,
    rate: f64,
) -> Result<(Client, u64, u64)> {
    const TRIES: u32 = 4;
    for attempt in 0..TRIES {
        std::thread::sleep(closed_for(info, rate) * 2u32.pow(attempt));
        match reconnect_and_check(port, trial, last)? {
            Reconnect::Latched(client, latched) => return Ok((client, last, latched)),
            Reconnect::Early(client, tick) => {
                println!(
                    "trial {trial}: no fault yet {} ticks after the last frame: the reconnect \
                     may have come before the watchdog expired; closing again",
                    tick - last
                );
                last = tick;
                drop(client);
            }
        }
    }
    anyhow::bail!(
        "trial {trial}: no LinkLost after {TRIES} closes of the port: the watchdog did not \
         fire, or the guest barely ran"
    )
}

/// How long each trial lets the program run before the port closes.
fn run_for(trial: u32) -> Duration {
    Duration::from_millis(30 + u64::from(trial * 53 % 250))
}

/// Time to wait with the port closed: the bound at the device's measured
/// pace, with margin for that pace to drop.
fn closed_for(info: &Info, ticks_per_s: f64) -> Duration {
    let rate = ticks_per_s.clamp(f64::from(info.tick_hz) / 20.0, f64::from(info.tick_hz));
    Duration::from_secs_f64(1.5 * bound_ticks(info) as f64 / rate + 0.1)
}

#[test]
fn hil_sim_ramps_down_after_every_link_loss() {
    const TRIALS: u32 = 20;
    let dir = common::out_dir("link-loss");
    let sim = common::Sim::serve(&["--out", dir.to_str().expect("utf-8 path")]);
    let port = sim.port.clone();
    let (mut client, info) = Client::connect(&port).expect("connect");
    let mut trials = Vec::new();
    for trial in 0..TRIALS {
        let (last, rate) =
            start_then_close(client, trial, run_for(trial)).unwrap_or_else(|e| panic!("{e:#}"));
        let (c, last, latched) =
            wait_for_latch(&port, &info, trial, last, rate).unwrap_or_else(|e| panic!("{e:#}"));
        client = c;
        trials.push((last, latched));
    }
    drop(client);
    sim.finish();

    // The simulator's record: tick, state and setpoints every 10 ms.
    let csv = common::Csv::read(&dir.join("coils.csv"));
    let ticks = csv.f64s("tick");
    let sp: Vec<Vec<f64>> = ["sp_x_mt", "sp_y_mt", "sp_z_mt"]
        .iter()
        .map(|c| csv.f64s(c))
        .collect();
    let bound = bound_ticks(&info);
    let mut worst = 0u64;
    let mut worst_ramp = 0u64;
    for (trial, &(last, latched)) in trials.iter().enumerate() {
        // The field was on when the link went...
        let on = ticks
            .iter()
            .rposition(|&t| t as u64 <= last)
            .expect("a record before the last frame");
        assert!(
            (0..3).any(|a| sp[a][on] != 0.0),
            "trial {trial}: field already zero at the last frame"
        );
        // ...and the first record after it with every axis at zero.
        let zero = (on..ticks.len())
            .find(|&i| (0..3).all(|a| sp[a][i] == 0.0))
            .unwrap_or_else(|| panic!("trial {trial}: the field never reached zero"));
        let zero_tick = ticks[zero] as u64;
        let taken = zero_tick - last;
        assert!(
            taken <= bound,
            "trial {trial}: zero {taken} ticks after the last frame, bound {bound}"
        );
        worst = worst.max(taken);
        worst_ramp = worst_ramp.max(zero_tick.saturating_sub(latched));
    }
    let ms = |t: u64| t as f64 * 1000.0 / f64::from(info.tick_hz);
    println!(
        "link loss on hil-sim: {TRIALS} trials; worst time from the last frame to zero field \
         {worst} ticks ({:.1} ms, to within one 10 ms record), worst ramp after the latch \
         {worst_ramp} ticks ({:.1} ms); bound {bound} ticks ({:.1} ms)",
        ms(worst),
        ms(worst_ramp),
        ms(bound)
    );
}

#[test]
fn qemu_ramps_down_after_every_link_loss() {
    const TRIALS: u32 = 3;
    let qemu = Qemu::start().unwrap_or_else(|e| panic!("qemu: cannot start: {e:#}"));
    let port = qemu.port().to_string();
    let result = (|| -> Result<()> {
        let (mut client, info) = Client::connect(&port)?;
        for trial in 0..TRIALS {
            let (last, rate) = start_then_close(client, trial, run_for(trial))?;
            let (c, last, latched) = wait_for_latch(&port, &info, trial, last, rate)?;
            println!(
                "link loss on qemu, trial {trial}: LinkLost latched {} ticks after the last frame",
                latched - last
            );
            client = c;
        }
        Ok(())
    })();
    if let Err(e) = result {
        panic!("qemu: {e:#}\n--- qemu output ---\n{}", qemu.log());
    }
}
