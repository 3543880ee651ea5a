//! Safety behaviour of the QEMU board image (`firmware/boards/qemu-lm3s6965`)
//! that only the board can show: the drivers' enable line, the watchdog,
//! the HardFault handler and the stack layout, the sleep of the main loop,
//! and the timing and receive counters the board hands to the core.
//!
//! Each test boots the image with QEMU's GDB stub on a Unix socket and,
//! besides talking to the device over its pty as a host does, looks at
//! and disturbs the emulated chip from outside as a debugger on a bench
//! would: it reads the enable pin in the GPIO data register, paints and
//! reads the stack, writes a counter or the image's fault-injection flag,
//! moves the stack pointer, stops on an instruction. Attaching pauses
//! the guest; the tests that count ticks run its clock on instructions
//! only (see [`Clock`]), so that a look costs the device no ticks.
//!
//! Needs the image (`scripts/build-firmware qemu-lm3s6965`) and
//! `qemu-system-arm`; fails, never skips, without them.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{bail, ensure, Context, Result};
use helmsman_protocol::{
    DeviceMessage, Fault, HostMessage, Segment, Start, State, Status, Waveform,
};
use helmsman_tests::elf::Symbols;
use helmsman_tests::gdb::Gdb;
use helmsman_tests::{paths, Backend, Client, Qemu};

/// PB0's data register, masked to PB0 (address bits 9..2 select the pins a
/// GPIO data access touches): the drivers' enable line, high = on.
const ENABLE_DATA: u32 = 0x4000_5004;

/// `wfi`, as it lies in memory.
const WFI: [u8; 2] = [0x30, 0xBF];
/// `b .`, a spin loop of one Thumb instruction.
const SPIN: [u8; 2] = [0xFE, 0xE7];

/// What the stack is painted with before it is measured.
const PAINT: u32 = 0xC0FF_EE55;

/// The image's fault-injection flag: while non-zero, SysTick counts nothing.
const TICK_STALL: &str = "HELMSMAN_INJECT_TICK_STALL";
/// The image's fault-injection flag: while non-zero, the UART's receive
/// interrupt clears itself and takes nothing.
const RX_INTERRUPT_LOSS: &str = "HELMSMAN_INJECT_RX_INTERRUPT_LOSS";

/// The board's tick counter (a static of its `tick` module).
const TICK_COUNT: &str = "4tick5COUNT";
/// The board's receive counters (statics of its `uart` module).
const RX_OVERFLOWS: &str = "4uart12RX_OVERFLOWS";
const RX_ERRORS: &str = "4uart9RX_ERRORS";

/// The image's `MAX_TICK_BACKLOG`: the backlog past which it latches
/// `TickOverrun`.
const MAX_TICK_BACKLOG: u32 = 5000;

/// QEMU is a real-time process: one at a time, so that none is starved.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The booted image, its GDB stub and its symbols.
struct Rig {
    qemu: Qemu,
    dir: PathBuf,
    socket: PathBuf,
    symbols: Symbols,
}

impl Rig {
    /// Boots the image with a GDB stub, in the given [`Clock`].
    fn boot(clock: Clock) -> Result<Self> {
        let image = paths::qemu_image();
        let symbols = Symbols::read(&image)?;
        static BOOTS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = BOOTS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("helmsman-qemu-safety-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let socket = dir.join("gdb.sock");
        let mut extra = vec![
            "-chardev".to_string(),
            format!(
                "socket,id=gdb0,path={},server=on,wait=off",
                socket.display()
            ),
            "-gdb".to_string(),
            "chardev:gdb0".to_string(),
        ];
        match clock {
            Clock::Sleeping => {}
            Clock::Paused => extra.push("-S".to_string()),
            Clock::Instructions => {
                extra.extend(["-icount".to_string(), "shift=2,sleep=off".to_string()])
            }
        }
        let qemu = Qemu::boot_with(&image, &extra)?;
        Ok(Rig {
            qemu,
            dir,
            socket,
            symbols,
        })
    }

    fn gdb(&self) -> Result<Gdb> {
        Gdb::attach(&self.socket)
    }

    fn connect(&self) -> Result<Client> {
        Ok(Client::connect(self.qemu.port())?.0)
    }

    /// The address of the one symbol whose name contains `part`.
    fn symbol(&self, part: &str) -> Result<u32> {
        self.symbols.address_containing(part)
    }

    /// Whether the drivers' enable line is high now.
    fn enable_line(&self) -> Result<bool> {
        let mut gdb = self.gdb()?;
        let data = gdb.read_u32(ENABLE_DATA)?;
        gdb.detach()?;
        Ok(data & 1 != 0)
    }

    /// A debugger session with the guest stopped on the main loop's `wfi`,
    /// about to sleep: its idle check found no tick pending and no byte
    /// received. Returns the session and the address of that `wfi`.
    fn stop_at_idle(&self) -> Result<(Gdb, u32)> {
        let (main, size) = self.symbols.span_containing("__cortex_m_rt_main")?;
        let start = main & !1; // the Thumb bit
        let mut gdb = self.gdb()?;
        let code = gdb.read(start, size as usize)?;
        let wfis: Vec<u32> = (0..code.len() / 2)
            .filter(|&i| code[2 * i..2 * i + 2] == WFI)
            .map(|i| start + 2 * i as u32)
            .collect();
        let [wfi] = wfis[..] else {
            bail!("want one wfi in the main loop, found them at {wfis:x?}");
        };
        gdb.insert_breakpoint(wfi)?;
        for _ in 0..10 {
            gdb.resume()?;
            if gdb.wait_stop(Duration::from_secs(5))?.is_none() {
                gdb.interrupt()?;
            }
            if gdb.pc()? == wfi {
                gdb.remove_breakpoint(wfi)?;
                return Ok((gdb, wfi));
            }
        }
        bail!("the guest never reached the main loop's wfi")
    }

    /// Writes `value` to the 32-bit static whose name contains `part`.
    fn poke(&self, part: &str, value: u32) -> Result<()> {
        let address = self.symbol(part)?;
        let mut gdb = self.gdb()?;
        gdb.write_u32(address, value)?;
        gdb.detach()
    }

    /// The stack region: from its lowest address (`_stack_end`) to its top
    /// (`_stack_start`, where it starts and grows down from).
    fn stack(&self) -> Result<(u32, u32)> {
        Ok((
            self.symbols.address("_stack_end")?,
            self.symbols.address("_stack_start")?,
        ))
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// How the guest's clock runs.
#[derive(Clone, Copy)]
enum Clock {
    /// As the suite boots the image (`-icount shift=2`): while the guest
    /// sleeps its clock follows the host's, so it also runs on while a
    /// debugger holds the guest, and QEMU makes up at once for time the
    /// host did not give it: SysTick then fires back to back, and the
    /// core sees a tick backlog that the image did not cause.
    Sleeping,
    /// The same, held before the first instruction until a debugger lets
    /// it go (`-S`).
    Paused,
    /// Counted in instructions only (`sleep=off`: a sleeping guest's clock
    /// jumps to its next timer): a backlog is then the image's own.
    Instructions,
}

/// Boots a rig and runs `check` on it; panics with QEMU's output if it
/// fails.
fn run(clock: Clock, check: impl FnOnce(&mut Rig) -> Result<()>) {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = Rig::boot(clock).unwrap_or_else(|e| panic!("cannot boot the image: {e:#}"));
    if let Err(e) = check(&mut rig) {
        panic!("{e:#}\n--- QEMU output ---\n{}", rig.qemu.log());
    }
}

/// Holds a constant `mt` on x and waits until the coil current follows.
fn hold_x(client: &mut Client, mt: f32) -> Result<Status> {
    client.command(&HostMessage::SetWaveforms {
        axes: [Waveform::constant(mt), Waveform::ZERO, Waveform::ZERO],
    })?;
    // 2 mT/A on the reference coils; the loop settles within ~10 ms.
    let amps = mt / 2.0;
    wait_for(client, "the x current to follow the field", |s| {
        (s.current_a[0] - amps).abs() < 0.05 * amps
    })
}

fn wait_for(client: &mut Client, what: &str, done: impl Fn(&Status) -> bool) -> Result<Status> {
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut last = None;
    while Instant::now() < deadline {
        let status = client.status()?;
        if done(&status) {
            return Ok(status);
        }
        last = Some(status);
        thread::sleep(Duration::from_millis(10));
    }
    bail!("waiting for {what}: last status {last:?}")
}

/// Item: the drivers' enable line is written from the core's
/// `drivers_enabled` on every tick: low while idle, high while a field is
/// driven, low once an emergency stop arrives and while it is latched,
/// low again after `ClearFault` (idle) until a command makes a field. The
/// coil model obeys the pin (a disabled bridge lets the current freewheel
/// to zero against the supply), so the current shows it too.
///
/// Not shown here: that the pin falls on the very tick of the stop. By the
/// time the stop's reply is read many ticks have run; that it is the same
/// tick follows from the board writing the pin right after the tick that
/// returns `drivers_enabled == false`.
#[test]
fn drivers_enable_line_follows_an_emergency_stop() {
    run(Clock::Sleeping, |rig| {
        let mut client = rig.connect()?;
        ensure!(
            !rig.enable_line()?,
            "the enable line is high while the device is idle"
        );
        hold_x(&mut client, 10.0)?;
        ensure!(
            rig.enable_line()?,
            "the enable line is low while holding 10 mT"
        );

        // The stop latches when it is received and acts on the next tick:
        // wait for a status answered after a tick later than the latch.
        client.command(&HostMessage::EmergencyStop)?;
        let latched = wait_for(
            &mut client,
            "a tick after the stop",
            |s| matches!(s.fault, Some(record) if s.tick > record.tick),
        )?;
        ensure!(
            matches!(latched.fault, Some(record) if record.fault == Fault::EmergencyStop),
            "no emergency stop latched: {latched:?}"
        );
        ensure!(
            !rig.enable_line()?,
            "the enable line is still high after an emergency stop"
        );
        wait_for(&mut client, "the x current to freewheel to zero", |s| {
            s.current_a[0].abs() < 1e-3
        })?;
        ensure!(
            !rig.enable_line()?,
            "the enable line rose again while the stop is latched"
        );

        client.command(&HostMessage::ClearFault)?;
        wait_for(&mut client, "the fault to clear", |s| s.fault.is_none())?;
        ensure!(
            !rig.enable_line()?,
            "the enable line rose on ClearFault, with nothing to drive"
        );
        hold_x(&mut client, 4.0)?;
        ensure!(
            rig.enable_line()?,
            "the enable line stays low when a field is commanded after ClearFault"
        );
        Ok(())
    });
}

/// Item: the watchdog is fed only by ticks that complete. The tick timer
/// is made to stop (the image's fault-injection flag: SysTick still fires
/// but counts nothing) while the host keeps sending heartbeats and status
/// requests, so the main loop keeps running and answering. (Not flat out:
/// QEMU's guest clock, and with it the watchdog's, advances while the
/// guest sleeps; a host that never pauses leaves it little sleep.) Fed on every pass of
/// the loop, the watchdog would never fire and the coils would keep their
/// last voltage; the link watchdog, counted in ticks, would never fire
/// either. Fed by ticks only, it resets the chip: the device comes back
/// at tick zero, idle, with no field, and ticks run again.
#[test]
fn a_stopped_tick_timer_ends_in_a_watchdog_reset() {
    run(Clock::Sleeping, |rig| {
        let mut client = rig.connect()?;
        // A stored program and a held field: both are gone after a reset,
        // and nothing else takes both away without latching a fault.
        let program = [Segment {
            duration_us: 1000,
            repeat: 1,
            axes: [Waveform::constant(1.0), Waveform::ZERO, Waveform::ZERO],
        }];
        client.upload(3, &program)?;
        let holding = hold_x(&mut client, 10.0)?;
        ensure!(holding.program == Some(3), "{holding:?}");
        rig.poke(TICK_STALL, 1)?;

        let deadline = Instant::now() + Duration::from_secs(20);
        let mut replies = 0;
        let reset = loop {
            ensure!(
                Instant::now() < deadline,
                "no reset within 20 s of the tick timer stopping ({replies} heartbeats answered)"
            );
            // A heartbeat every 50 ms, as a host keeps the link alive;
            // unanswered requests while the chip resets are expected.
            thread::sleep(Duration::from_millis(50));
            if client.command(&HostMessage::Heartbeat).is_ok() {
                replies += 1;
            }
            if let Ok(status) = client.status() {
                if status.program.is_none() {
                    break status;
                }
                // Until the reset the field stays commanded: no tick runs
                // to ramp it down.
                ensure!(
                    status.state == State::Holding && status.setpoint_mt[0] > 0.0,
                    "the device changed while its ticks were stopped: {status:?}"
                );
            }
        };
        ensure!(
            reset.state == State::Idle && reset.fault.is_none() && reset.setpoint_mt == [0.0; 3],
            "the device did not come back from the reset idle and unpowered: {reset:?}"
        );
        ensure!(
            !rig.enable_line()?,
            "the enable line is high after the reset"
        );
        let later = wait_for(&mut client, "ticks to run again", |s| s.tick > reset.tick)?;
        ensure!(later.state == State::Idle, "after the reset: {later:?}");
        Ok(())
    });
}

/// Item: the line is read even when its receive interrupt is lost. QEMU's
/// PL011 raises that interrupt only when a byte brings its FIFO to the
/// trigger level; bytes that arrive while the UART is set up after a reset
/// are in the FIFO when the set-up clears the interrupt, and the FIFO then
/// fills without raising it again (found under load: after the watchdog
/// reset above, the device ticked on and answered nothing, its FIFO full).
/// Here the interrupt is lost on purpose (the image's fault-injection
/// flag: it clears itself and takes nothing), for every byte of several
/// requests: the main loop, which empties the FIFO itself, answers them
/// all, and nothing is dropped; a loop that waited for the interrupt would
/// answer none.
#[test]
fn requests_are_answered_when_the_receive_interrupt_is_lost() {
    run(Clock::Instructions, |rig| {
        let mut client = rig.connect()?;
        client.status()?;
        rig.poke(RX_INTERRUPT_LOSS, 1)?;
        for _ in 0..5 {
            client
                .status()
                .context("a request went unanswered with the receive interrupt lost")?;
        }
        hold_x(&mut client, 3.0)?;
        rig.poke(RX_INTERRUPT_LOSS, 0)?;
        let after = client.status()?;
        ensure!(
            after.rx_overflows == 0 && after.rx_errors == 0 && after.fault.is_none(),
            "bytes were dropped or the device faulted: {after:?}"
        );
        Ok(())
    });
}

/// Item: no tick is slept through. The main loop checks for work with
/// interrupts masked and then sleeps (`wfi` wakes on a pending interrupt
/// even while masked); checked unmasked, a SysTick taken between the check
/// and `wfi` is slept through until the next interrupt, and the core runs
/// that tick late, two back to back. The window is a few instructions, so
/// a debugger widens it: the guest is stopped on the main loop's `wfi`
/// (the check found nothing to do), runs a spin loop in RAM for a few
/// milliseconds, long enough for several SysTicks, and goes on at the
/// `wfi`. With the check masked the ticks stay pending and `wfi` returns
/// at once: the next tick runs with nothing more pending. Unmasked, the
/// interrupts are taken during the spin and `wfi` sleeps through them:
/// the next tick runs with all of them pending.
#[test]
fn a_tick_that_comes_between_the_idle_check_and_wfi_is_not_slept_through() {
    run(Clock::Instructions, |rig| {
        let mut client = rig.connect()?;
        let (spin, _) = rig.stack()?; // the stack's far end is never used
        let mut gdb = rig.gdb()?;
        gdb.write(spin, &SPIN)?;
        gdb.detach()?;
        client.status()?; // the worst backlog counts from here

        let (mut gdb, wfi) = rig.stop_at_idle()?;
        gdb.set_pc(spin)?;
        gdb.resume()?;
        thread::sleep(Duration::from_millis(5));
        gdb.interrupt()?;
        gdb.set_pc(wfi)?;
        gdb.detach()?;

        let status = client.status()?;
        ensure!(
            status.worst_tick_backlog == 0,
            "a tick that came before wfi was slept through: the next ran with {} more \
             pending: {status:?}",
            status.worst_tick_backlog
        );
        ensure!(status.fault.is_none(), "{status:?}");
        Ok(())
    });
}

/// Item: the board hands the core its timing and its receive counters,
/// and `Status` reports them. Timer ticks are added to the board's tick
/// counter while the guest is paused (as if the timer had run on while the
/// loop was held up by a long request), and its receive counters are set
/// as its UART interrupt counts them; QEMU's pty delivers neither overruns
/// nor framing errors, and no request it can carry holds the loop up by a
/// whole tick on this image, so neither happens by itself here.
#[test]
fn status_reports_tick_backlog_and_receive_counters() {
    run(Clock::Instructions, |rig| {
        let mut client = rig.connect()?;
        let clean = client.status()?;
        ensure!(
            clean.tick_backlog == 0 && clean.rx_overflows == 0 && clean.rx_errors == 0,
            "a clean start reports backlog or receive errors: {clean:?}"
        );
        // A 64-segment upload and commit, the longest requests there are.
        let program: Vec<Segment> = (0..64)
            .map(|i| Segment {
                duration_us: 1000,
                repeat: 1,
                axes: [
                    Waveform::sine(5.0, 2.0 + 0.2 * i as f32, 0.0),
                    Waveform::square(4.0, 20.0, 90.0),
                    Waveform::ramp(-3.0, 3.0, 0.5),
                ],
            })
            .collect();
        client.status()?;
        client.upload(7, &program)?;
        let committed = client.status()?;
        println!(
            "worst tick backlog over a 64-segment upload: {}",
            committed.worst_tick_backlog
        );

        // The board hands the core its counters before every tick.
        rig.poke(RX_OVERFLOWS, 3)?;
        rig.poke(RX_ERRORS, 2)?;
        wait_for(
            &mut client,
            "the receive counters (3 overflows, 2 errors)",
            |s| s.rx_overflows == 3 && s.rx_errors == 2,
        )?;

        // Timer ticks added while the loop is about to sleep with none
        // pending: it sleeps until the next one and then finds `n` more
        // pending than the tick it runs.
        let count = rig.symbol(TICK_COUNT)?;
        let add_ticks = |n: u32| -> Result<()> {
            let (mut gdb, _) = rig.stop_at_idle()?;
            let ticks = gdb.read_u32(count)?;
            gdb.write_u32(count, ticks.wrapping_add(n))?;
            gdb.detach()
        };
        hold_x(&mut client, 6.0)?;
        client.status()?;
        add_ticks(2)?;
        let late = client.status()?;
        ensure!(
            late.worst_tick_backlog == 2 && late.fault.is_none(),
            "two ticks behind: worst backlog {} (want 2), {late:?}",
            late.worst_tick_backlog
        );
        wait_for(&mut client, "the loop to catch up", |s| {
            s.tick_backlog == 0 && s.worst_tick_backlog == 0
        })?;
        // One more than this image lets pass (`MAX_TICK_BACKLOG` of the
        // board, 5000: a board uses the core's 2) latches `TickOverrun`
        // and takes the drivers off.
        add_ticks(MAX_TICK_BACKLOG + 1)?;
        let overrun = client.status()?;
        ensure!(
            overrun.worst_tick_backlog == MAX_TICK_BACKLOG + 1
                && matches!(overrun.fault, Some(record) if record.fault == Fault::TickOverrun),
            "{} ticks behind: {overrun:?}",
            MAX_TICK_BACKLOG + 1
        );
        ensure!(
            !rig.enable_line()?,
            "the enable line is high after a tick overrun"
        );

        Ok(())
    });
}

/// Item: a stack overflow faults instead of running into `.data` and
/// `.bss` (flip-link puts the stack below them, so its end is the bottom of
/// RAM), and the HardFault handler leaves the same safe state as a panic:
/// drivers off, and on this image QEMU ends with a failure status. The
/// stack pointer is moved to the stack's end while a field is held, so
/// the next exception entry (the next tick) pushes below RAM.
#[test]
fn a_stack_overflow_ends_in_the_hard_fault_handler() {
    run(Clock::Sleeping, |rig| {
        let mut client = rig.connect()?;
        hold_x(&mut client, 10.0)?;
        let (end, _) = rig.stack()?;
        let mut gdb = rig.gdb()?;
        gdb.set_sp(end)?;
        gdb.detach()?;
        let status = rig.qemu.wait_exit(Duration::from_secs(10))?;
        let log = rig.qemu.log();
        ensure!(
            matches!(status, Some(s) if !s.success()),
            "QEMU did not end with a failure after a stack overflow: {status:?}"
        );
        ensure!(
            log.contains("helmsman-qemu: HardFault"),
            "the HardFault handler did not run"
        );
        Ok(())
    });
}

/// Measurement: the stack's high-water mark, by painting it before the
/// first instruction and reading how much of the paint was overwritten:
/// once after start-up (which builds the device through copies on the
/// stack, the deepest path), then, painted again, after two seconds of
/// operation: a 64-segment program of sines, squares and ramps playing,
/// telemetry at 1 kHz, requests, an emergency stop. Both must stay within
/// three quarters of the stack region; the figures are in the board's
/// README.
#[test]
fn stack_use_stays_within_its_region() {
    run(Clock::Paused, |rig| {
        let (end, start) = rig.stack()?;
        let size = start - end;
        let paint = |gdb: &mut Gdb, below: u32| -> Result<()> {
            let words = (below.min(start) - end) / 4;
            let bytes: Vec<u8> = (0..words).flat_map(|_| PAINT.to_le_bytes()).collect();
            gdb.write(end, &bytes)
        };
        let used = |gdb: &mut Gdb| -> Result<u32> {
            let stack = gdb.read(end, size as usize)?;
            let untouched = stack
                .chunks(4)
                .take_while(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]) == PAINT)
                .count() as u32;
            Ok(size - 4 * untouched)
        };

        let mut gdb = rig.gdb()?;
        paint(&mut gdb, start)?;
        gdb.detach()?;
        let mut client = rig.connect()?;
        let mut gdb = rig.gdb()?;
        let start_up = used(&mut gdb)?;
        let sp = gdb.sp()?;
        paint(&mut gdb, sp)?;
        gdb.detach()?;

        let program: Vec<Segment> = (0..64)
            .map(|i| Segment {
                duration_us: 20_000,
                repeat: 2,
                axes: match i % 3 {
                    0 => [
                        Waveform::sine(20.0, 3.0, 0.0),
                        Waveform::sine(15.0, 3.0, 90.0),
                        Waveform::sine(10.0, 3.0, 180.0),
                    ],
                    1 => [
                        Waveform::square(10.0, 25.0, 0.0),
                        Waveform::square(8.0, 25.0, 90.0),
                        Waveform::constant(5.0),
                    ],
                    _ => [
                        Waveform::ramp(-20.0, 20.0, 0.1),
                        Waveform::ramp(10.0, -10.0, 0.1),
                        Waveform::ZERO,
                    ],
                },
            })
            .collect();
        client.upload(1, &program)?;
        client.command(&HostMessage::Subscribe { rate_hz: 1000 })?;
        client.command(&HostMessage::Run {
            id: 1,
            start: Start::Now,
        })?;
        let until = Instant::now() + Duration::from_secs(2);
        while Instant::now() < until {
            client.status()?;
            client.command(&HostMessage::Heartbeat)?;
            while let Some(event) = client.next_event(Duration::ZERO)? {
                // A host starved for 500 ms trips the link watchdog; the
                // fault's path is then measured too.
                if let DeviceMessage::Fault(record) = event {
                    println!("fault during the workload: {record:?}");
                }
            }
        }
        client.command(&HostMessage::EmergencyStop)?;
        client.command(&HostMessage::ClearFault)?;
        client.command(&HostMessage::Subscribe { rate_hz: 0 })?;
        let mut gdb = rig.gdb()?;
        let operation = used(&mut gdb)?;
        gdb.detach()?;

        println!(
            "stack region {size} B; used at most {start_up} B during start-up, \
             {operation} B in operation"
        );
        for (what, bytes) in [("start-up", start_up), ("operation", operation)] {
            ensure!(
                bytes <= size / 4 * 3,
                "{what} uses {bytes} B of the {size} B stack: less than a quarter is left"
            );
        }
        Ok(())
    });
}

#[test]
fn the_image_has_the_symbols_these_tests_use() {
    let symbols = Symbols::read(Path::new(&paths::qemu_image())).unwrap_or_else(|e| {
        panic!("{e:#}: build the image with scripts/build-firmware qemu-lm3s6965")
    });
    for part in [
        TICK_STALL,
        RX_INTERRUPT_LOSS,
        TICK_COUNT,
        RX_OVERFLOWS,
        RX_ERRORS,
    ] {
        symbols.address_containing(part).unwrap();
    }
    let (end, start) = (
        symbols.address("_stack_end").unwrap(),
        symbols.address("_stack_start").unwrap(),
    );
    // flip-link: the stack at the bottom of RAM, static data above it.
    assert_eq!(
        end, 0x2000_0000,
        "the stack does not end at the bottom of RAM"
    );
    assert!(start > end);
}
