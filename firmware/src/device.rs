//! The whole device core: protocol engine, modes, and the per-tick pipeline
//! waveform -> limiter -> field to current -> current loop -> supervisor.

use heapless::String;
use helmsman_protocol::limits::MAX_TELEMETRY_HZ;
use helmsman_protocol::{
    frame, DeviceMessage, Fault, FaultRecord, Field, FrameError, HostMessage, Info, NackReason,
    Start, State, Status, Telemetry, MAX_FRAME_LEN, PROTOCOL_VERSION,
};

use crate::config::{Config, Identity};
use crate::current::CurrentLoop;
use crate::limiter::{self, Limiter};
use crate::outbox::Outbox;
use crate::program::ProgramStore;
use crate::safety::{Supervisor, Watchdog};
use crate::sequencer::{Sequencer, Step};
use crate::waveform::{self, Generator};

/// What one control tick produces.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Output {
    /// Field setpoint after limits and slew, mT.
    pub setpoint_mt: [f32; 3],
    /// Current setpoint, A.
    pub current_ref_a: [f32; 3],
    /// Current-loop output: the voltage the driver should apply, V.
    pub voltage_v: [f32; 3],
    /// Whether the drivers' hardware enable line may be high this tick.
    ///
    /// False at power-on and whenever the device is idle (nothing to drive:
    /// no waveform, program or ramp, and a zero setpoint), and false from
    /// the very tick on which any fault latches or an emergency stop is
    /// received, until `ClearFault` and a new command that makes a field.
    /// True while the current loop drives, the link-loss ramp included
    /// (it needs the drivers to bring the field down under control). A
    /// board lowers the line whenever this is false, whatever the voltage
    /// says; `voltage_v` is zero then too.
    pub drivers_enabled: bool,
}

/// What the device is doing: mode and fault in one state, so that no
/// combination the device must not be in (a fault latched while a
/// waveform plays, a hard-zeroed output with no fault to clear) can be
/// written down. The table of `firmware/README.md` (*States*) says what
/// each fault and each message does in each state.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    /// Zero setpoint, nothing to play, drivers off.
    Idle,
    /// Playing `SetWaveforms`; time counts from `start` (the first tick).
    Holding {
        gens: [Generator; 3],
        start: Option<u64>,
    },
    /// A program is armed or playing in the sequencer.
    Program,
    /// Slewing to zero after `Stop`, a program's end, or `ClearFault`
    /// during a link-loss ramp; then `Idle`.
    RampingDown,
    /// `LinkLost` latched: slewing to zero under the slew limit (the host
    /// is gone, not the hardware); then `Faulted` with the same record.
    LinkLossRamp { latched: Latched },
    /// A fault latched: the output is exactly zero and the drivers are off
    /// until `ClearFault`.
    Faulted { latched: Latched },
}

/// A latched fault: the first one's record, and how many came after it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Latched {
    record: FaultRecord,
    /// Faults reported while this one was latched, saturating.
    further: u32,
}

impl Latched {
    /// This fault with one more reported after it.
    fn and_one_more(self) -> Latched {
        Latched {
            further: self.further.saturating_add(1),
            ..self
        }
    }
}

impl Mode {
    /// The latched fault, in the two states that hold one.
    fn latched(&self) -> Option<Latched> {
        match *self {
            Mode::LinkLossRamp { latched } | Mode::Faulted { latched } => Some(latched),
            _ => None,
        }
    }
}

/// How many recently executed frames the device remembers, so that a late
/// copy of one (a retransmission that crossed its reply, or a duplicate a
/// bridge let through after the next request) is answered again instead of
/// executed again.
pub const RECENT_FRAMES: usize = 4;

/// A frame executed recently, for answering a repeat without executing it.
struct Executed {
    seq: u16,
    reply: DeviceMessage,
}

/// The whole device core. `N` is the program capacity in segments; the
/// store holds two banks of `N` (about 80 bytes each).
pub struct Device<const N: usize> {
    config: Config,
    identity: Identity,
    decoder: frame::Decoder,
    outbox: Outbox,
    /// The last [`RECENT_FRAMES`] executed frames, oldest first.
    recent: heapless::Deque<Executed, RECENT_FRAMES>,
    programs: ProgramStore<N>,
    mode: Mode,
    sequencer: Sequencer,
    limiter: Limiter,
    /// Amperes per millitesla of each axis, `1 / mt_per_a` taken once.
    a_per_mt: [f32; 3],
    loops: [CurrentLoop; 3],
    supervisor: Supervisor,
    watchdog: Watchdog,
    now: u64,
    /// Timer ticks pending beyond the one being run, as the board last
    /// reported ([`Device::note_timing`]).
    tick_backlog: u32,
    /// The largest backlog since the last `GetStatus`.
    worst_tick_backlog: u32,
    /// The board's cumulative receive counters ([`Device::note_link_errors`]).
    rx_overflows: u32,
    rx_errors: u32,
    telemetry_period: u64,
    last_telemetry: u64,
    current_a: [f32; 3],
}

impl<const N: usize> Device<N> {
    /// A device for `config` (sanitized first, see [`Config::sanitized`]),
    /// idle with zero output.
    pub fn new(config: Config, identity: Identity) -> Self {
        let config = config.sanitized();
        let dt = config.dt();
        let c = &config.coils;
        let tr = config.current_rise_time_s;
        Device {
            identity,
            decoder: frame::Decoder::new(),
            outbox: Outbox::new(),
            recent: heapless::Deque::new(),
            programs: ProgramStore::new(),
            mode: Mode::Idle,
            sequencer: Sequencer::new(config.tick_hz),
            limiter: Limiter::new(&config),
            a_per_mt: [
                1.0 / c[0].mt_per_a,
                1.0 / c[1].mt_per_a,
                1.0 / c[2].mt_per_a,
            ],
            loops: [
                CurrentLoop::new(&c[0], tr, dt),
                CurrentLoop::new(&c[1], tr, dt),
                CurrentLoop::new(&c[2], tr, dt),
            ],
            supervisor: Supervisor::new(&config),
            watchdog: Watchdog::new(config.ms_to_ticks(config.watchdog_ms)),
            now: 0,
            tick_backlog: 0,
            worst_tick_backlog: 0,
            rx_overflows: 0,
            rx_errors: 0,
            telemetry_period: 0,
            last_telemetry: 0,
            current_a: [0.0; 3],
            config,
        }
    }

    /// The configuration in force (sanitized).
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<FaultRecord> {
        self.mode.latched().map(|l| l.record)
    }

    /// Frames dropped because the host did not read them in time.
    pub fn dropped_frames(&self) -> u32 {
        self.outbox.dropped()
    }

    /// The answer to `Hello`.
    pub fn info(&self) -> Info {
        Info {
            firmware: truncated(self.identity.firmware),
            firmware_version: truncated(self.identity.version),
            protocol_version: PROTOCOL_VERSION,
            limits_mt: self.config.limits_mt,
            slew_mt_per_s: self.config.slew_mt_per_s,
            field_per_current_mt_per_a: self.config.coils.map(|c| c.mt_per_a),
            magnitude_limit_mt: self.config.magnitude_limit_mt,
            tick_hz: self.config.tick_hz,
            program_capacity: self.programs.capacity(),
            watchdog_ms: self.config.watchdog_ms,
            capabilities: self.identity.capabilities,
        }
    }

    /// What the device is doing.
    pub fn state(&self) -> State {
        match self.mode {
            Mode::Idle => State::Idle,
            Mode::Holding { .. } => State::Holding,
            Mode::Program if self.sequencer.is_playing() => State::Running,
            Mode::Program => State::Armed,
            Mode::RampingDown | Mode::LinkLossRamp { .. } => State::RampingDown,
            Mode::Faulted { .. } => State::Faulted,
        }
    }

    /// The answer to `GetStatus`.
    pub fn status(&self) -> Status {
        Status {
            tick: self.now,
            state: self.state(),
            fault: self.fault(),
            program: self.programs.committed_id(),
            segment: self.sequencer.segment(),
            setpoint_mt: self.limiter.setpoint(),
            current_a: self.current_a,
            temperature_rise_k: self.supervisor.temperature_rise_k(),
            further_faults: self.mode.latched().map_or(0, |l| l.further),
            tick_backlog: self.tick_backlog,
            worst_tick_backlog: self.worst_tick_backlog,
            rx_overflows: self.rx_overflows,
            rx_errors: self.rx_errors,
        }
    }

    /// The board's report on the timing of the tick it is about to run:
    /// `backlog_ticks` timer ticks are pending beyond that one (0 when the
    /// ticks keep up). Called before each [`Device::tick`]. The backlog and
    /// its worst value since the last `GetStatus` are reported in `Status`;
    /// a backlog above `Config::max_tick_backlog` latches
    /// `Fault::TickOverrun` on the next tick.
    pub fn note_timing(&mut self, backlog_ticks: u32) {
        self.tick_backlog = backlog_ticks;
        self.worst_tick_backlog = self.worst_tick_backlog.max(backlog_ticks);
    }

    /// The board's cumulative receive counters since power-on: bytes lost
    /// because the receiver was not read in time (`rx_overflows`) and
    /// bytes received with a framing, parity or noise error (`rx_errors`).
    /// Reported in `Status` as given.
    pub fn note_link_errors(&mut self, rx_overflows: u32, rx_errors: u32) {
        self.rx_overflows = rx_overflows;
        self.rx_errors = rx_errors;
    }

    /// Next frame to send to the host, encoded with the protocol's framing:
    /// replies first, then fault events, then telemetry.
    pub fn pop_tx(&mut self, out: &mut [u8; MAX_FRAME_LEN]) -> Option<usize> {
        self.outbox.pop(out)
    }

    // ------------------------------------------------------------ receive

    /// Bytes received from the host at device tick `now`. Decodes frames,
    /// executes each complete one at once, and queues the replies. Damaged
    /// frames are dropped silently; an intact frame of another protocol
    /// version, of an unknown kind or with a malformed payload is answered
    /// with a `Nack` and does not enter the replay window, except an
    /// emergency stop of another version, which is executed and answered
    /// `Ack` (outside the window too). A frame that commands the device or
    /// is a `Heartbeat` feeds the link watchdog
    /// ([`HostMessage::feeds_watchdog`]), refused or not; one that only
    /// asks does not, nor does a frame that is no message of this version:
    /// a client that only watches the device must not keep on a field whose
    /// host has gone.
    pub fn receive(&mut self, now: u64, bytes: &[u8]) {
        for &b in bytes {
            match self.decoder.push::<HostMessage>(b) {
                None => {}
                Some(Ok(f)) => {
                    if f.message.feeds_watchdog() {
                        self.watchdog.feed(now);
                    }
                    self.execute(now, f.seq, f.message);
                }
                // An emergency stop is the same lone byte in every
                // version: executed whatever the version, so that a host
                // of another version can still stop the coils.
                Some(Err(FrameError::VersionMismatch {
                    seq,
                    lone_byte: Some(HostMessage::EMERGENCY_STOP_KIND),
                    ..
                })) => {
                    self.watchdog.feed(now);
                    self.emergency_stop(now, seq);
                }
                Some(Err(e)) => {
                    let reason = match e {
                        FrameError::VersionMismatch { .. } => NackReason::VersionMismatch {
                            device: PROTOCOL_VERSION,
                        },
                        FrameError::UnknownMessage { .. } => NackReason::UnknownMessage,
                        FrameError::MalformedMessage { .. } => NackReason::MalformedMessage,
                        _ => continue,
                    };
                    if let Some(seq) = e.seq() {
                        self.outbox.reply(seq, DeviceMessage::Nack(reason));
                    }
                }
            }
        }
    }

    /// Executes one frame, or answers a repeat of a recent one again.
    ///
    /// A frame with the sequence number of one of the last
    /// [`RECENT_FRAMES`] executed frames is a repeat (the protocol's rule,
    /// `docs/protocol.md` §2): that frame's reply is sent again and nothing
    /// is executed, whatever the frame holds.
    ///
    /// `Hello`, `Stop` and `EmergencyStop` are the exceptions: an intact one
    /// is executed whenever it arrives, repeat or not. A `Hello` of this
    /// protocol's version starts a session and forgets the frames before
    /// it, so a new host that counts from 1 again is not mistaken for a
    /// repeat of the last one; a `Hello` of another version is refused and,
    /// as every refusal, changes nothing: the frames before it are still
    /// answered from the window, not executed again. Both stops are
    /// idempotent, so running a repeat again is harmless, whereas answering
    /// a stop from the record of another frame that shares its number (a
    /// host that reused a number, or one that lost count) would leave the
    /// field on. A stop or a refused `Hello` whose number is already
    /// recorded does not replace that record, so a late copy of the older
    /// frame is still not executed.
    fn execute(&mut self, now: u64, seq: u16, message: HostMessage) {
        if matches!(message, HostMessage::Hello { version } if version == PROTOCOL_VERSION) {
            self.recent.clear();
        }
        let recorded = self.recent.iter().find(|e| e.seq == seq);
        let always = matches!(
            message,
            HostMessage::Hello { .. } | HostMessage::Stop | HostMessage::EmergencyStop
        );
        if let (Some(done), false) = (recorded, always) {
            let reply = done.reply.clone();
            self.outbox.reply(seq, reply);
            return;
        }
        let recorded = recorded.is_some();
        let reply = if matches!(message, HostMessage::EmergencyStop) {
            self.emergency_stop(now, seq)
        } else {
            let reply = self.command(now, &message);
            self.outbox.reply(seq, reply.clone());
            reply
        };
        if recorded {
            return;
        }
        if self.recent.is_full() {
            self.recent.pop_front();
        }
        // Cannot fail: a slot was just freed if there was none.
        let _ = self.recent.push_back(Executed { seq, reply });
    }

    /// Latches the emergency stop (zero at once, in every state) and
    /// answers `seq` ahead of every reply still queued; returns the answer.
    fn emergency_stop(&mut self, now: u64, seq: u16) -> DeviceMessage {
        let reply = self.command(now, &HostMessage::EmergencyStop);
        self.outbox.reply_first(seq, reply.clone());
        reply
    }

    fn refuse_if_faulted(&self) -> Result<(), NackReason> {
        match self.fault() {
            Some(r) => Err(NackReason::Faulted { fault: r.fault }),
            None => Ok(()),
        }
    }

    fn command(&mut self, now: u64, message: &HostMessage) -> DeviceMessage {
        let result = match message {
            HostMessage::Hello { version } => {
                if *version != PROTOCOL_VERSION {
                    Err(NackReason::VersionMismatch {
                        device: PROTOCOL_VERSION,
                    })
                } else {
                    return DeviceMessage::Info(self.info());
                }
            }
            HostMessage::Ping | HostMessage::Heartbeat => Ok(()),
            HostMessage::GetStatus => {
                let status = self.status();
                // The worst lateness is "since the last GetStatus": the
                // next interval starts from the backlog now.
                self.worst_tick_backlog = self.tick_backlog;
                return DeviceMessage::Status(status);
            }
            HostMessage::SetWaveforms { axes } => self.set_waveforms(axes),
            HostMessage::ProgramBegin {
                id,
                segments,
                checksum,
            } => {
                if matches!(self.mode, Mode::Program) {
                    Err(NackReason::Busy)
                } else {
                    self.programs.begin(*id, *segments, *checksum)
                }
            }
            HostMessage::ProgramSegment { index, segment } => {
                self.programs.segment(&self.config, *index, segment)
            }
            HostMessage::ProgramCommit { id } => {
                if matches!(self.mode, Mode::Program) {
                    Err(NackReason::Busy)
                } else {
                    self.programs.commit(*id)
                }
            }
            HostMessage::Run { id, start } => self.run(now, *id, *start),
            HostMessage::Stop => {
                self.stop();
                Ok(())
            }
            HostMessage::EmergencyStop => {
                // A fault like any other: zero at once, in every state.
                self.raise(Fault::EmergencyStop, now);
                Ok(())
            }
            HostMessage::ClearFault => {
                self.clear_fault();
                Ok(())
            }
            HostMessage::Subscribe { rate_hz } => self.subscribe(now, *rate_hz),
        };
        match result {
            Ok(()) => DeviceMessage::Ack,
            Err(r) => DeviceMessage::Nack(r),
        }
    }

    fn set_waveforms(&mut self, axes: &[helmsman_protocol::Waveform; 3]) -> Result<(), NackReason> {
        self.refuse_if_faulted()?;
        limiter::check_axes(&self.config, axes)?;
        // Replaces whatever plays, a program included; the limiter slews
        // the transition.
        self.sequencer.cancel();
        self.mode = Mode::Holding {
            gens: waveform::generators(axes, self.config.tick_hz),
            start: None,
        };
        Ok(())
    }

    fn run(&mut self, now: u64, id: u32, start: Start) -> Result<(), NackReason> {
        self.refuse_if_faulted()?;
        if matches!(self.mode, Mode::Program) {
            return Err(NackReason::Busy);
        }
        if self.programs.program(id).is_none() {
            return Err(NackReason::NoProgram { id });
        }
        let at = match start {
            Start::Now => None,
            Start::AtTick(t) if t < now => return Err(NackReason::BadSequence),
            Start::AtTick(t) => Some(t),
        };
        self.sequencer.arm(at);
        self.mode = Mode::Program;
        Ok(())
    }

    /// `Stop`: what plays ramps down under the slew limit. Idle, ramping
    /// and faulted states are already on their way to zero, or at it.
    fn stop(&mut self) {
        if matches!(self.mode, Mode::Holding { .. } | Mode::Program) {
            self.sequencer.cancel();
            self.mode = Mode::RampingDown;
        }
    }

    /// `ClearFault`: a faulted device (at zero) becomes idle; during a
    /// link-loss ramp the fault is cleared and the ramp finishes. In any
    /// other state there is nothing to clear.
    fn clear_fault(&mut self) {
        self.mode = match self.mode {
            Mode::Faulted { .. } => Mode::Idle,
            Mode::LinkLossRamp { .. } => Mode::RampingDown,
            _ => return,
        };
        self.supervisor.reset_tracking();
    }

    fn subscribe(&mut self, now: u64, rate_hz: u16) -> Result<(), NackReason> {
        if rate_hz > MAX_TELEMETRY_HZ {
            return Err(NackReason::InvalidValue {
                field: Field::TelemetryRate,
                axis: None,
            });
        }
        self.telemetry_period = if rate_hz == 0 {
            0
        } else {
            (self.config.tick_hz / rate_hz as u32).max(1) as u64
        };
        self.last_telemetry = now;
        Ok(())
    }

    /// `fault` was found at `now`, in whatever state the device is.
    ///
    /// The first fault latches and is reported (in `Status` and once as a
    /// `Fault` event); one found while a fault is latched is counted and
    /// keeps the first one's record. Every fault but the first link loss
    /// sets the output to exactly zero at once and leaves the device
    /// `Faulted`, a link-loss ramp included; the first link loss ramps down
    /// under the slew limit instead. The current loops are reset by the
    /// tick, which does not drive while faulted.
    fn raise(&mut self, fault: Fault, now: u64) {
        let latched = match self.mode.latched() {
            Some(first) => first.and_one_more(),
            None => {
                let record = FaultRecord { fault, tick: now };
                self.outbox.fault(record);
                Latched { record, further: 0 }
            }
        };
        self.sequencer.cancel();
        if fault == Fault::LinkLost && latched.further == 0 {
            self.mode = Mode::LinkLossRamp { latched };
        } else {
            self.mode = Mode::Faulted { latched };
            self.limiter.zero();
        }
    }

    // --------------------------------------------------------------- tick

    /// Whether the watchdog guards anything: a program armed or running,
    /// waveforms held (all-zero ones too: the drivers are on, and a device
    /// whose host is gone must not keep them on), or a non-zero setpoint.
    fn guarded(&self) -> bool {
        match self.mode {
            Mode::Program | Mode::Holding { .. } => true,
            Mode::Idle | Mode::RampingDown => !self.limiter.is_zero(),
            // A latched fault is not watched again.
            Mode::LinkLossRamp { .. } | Mode::Faulted { .. } => false,
        }
    }

    /// The current loops' voltages for setpoints `current_ref_a`: closed
    /// on `measured_a` with sensing, feed-forward alone without; zero, and
    /// the loops reset, when not `driving`. One branch for the three axes,
    /// taken the same way on every tick of a state, rather than one per
    /// axis.
    #[inline]
    fn drive(
        &mut self,
        driving: bool,
        sense: bool,
        current_ref_a: [f32; 3],
        measured_a: [f32; 3],
    ) -> [f32; 3] {
        let [x, y, z] = &mut self.loops;
        if !driving {
            x.reset();
            y.reset();
            z.reset();
            [0.0; 3]
        } else if sense {
            [
                x.step(current_ref_a[0], measured_a[0]),
                y.step(current_ref_a[1], measured_a[1]),
                z.step(current_ref_a[2], measured_a[2]),
            ]
        } else {
            [
                x.open_loop(current_ref_a[0]),
                y.open_loop(current_ref_a[1]),
                z.open_loop(current_ref_a[2]),
            ]
        }
    }

    /// One control tick at device tick `now`: measured coil currents in (A),
    /// outputs out. Constant work per call, whatever the state.
    pub fn tick(&mut self, now: u64, measured_a: [f32; 3]) -> Output {
        self.now = now;
        if self.tick_backlog > self.config.max_tick_backlog {
            self.raise(Fault::TickOverrun, now);
        }
        if self.watchdog.expired(now) && self.guarded() {
            self.raise(Fault::LinkLost, now);
        }

        let target = match &mut self.mode {
            Mode::Idle | Mode::RampingDown | Mode::LinkLossRamp { .. } | Mode::Faulted { .. } => {
                [0.0; 3]
            }
            Mode::Holding { gens, start } => {
                let s = *start.get_or_insert(now);
                waveform::values(gens, now.saturating_sub(s))
            }
            Mode::Program => match self.sequencer.step(now, self.programs.committed()) {
                Step::Waiting => [0.0; 3],
                Step::Playing { target_mt, .. } => target_mt,
                Step::Finished => {
                    self.sequencer.cancel();
                    self.mode = Mode::RampingDown;
                    [0.0; 3]
                }
            },
        };

        // The two ramps end on the tick after their setpoint reached zero:
        // the current loop brings the coil to a setpoint a tick after it is
        // asked for (`current`), so the tick that asked for zero is driven
        // and the drivers go off only once the coil has been brought there.
        // The mode is looked at first: on most ticks it is no ramp, and the
        // setpoint need not be compared.
        let ramp_done = matches!(self.mode, Mode::RampingDown | Mode::LinkLossRamp { .. })
            && self.limiter.is_zero();
        let setpoint = if let Mode::Faulted { .. } = self.mode {
            self.limiter.zero();
            [0.0; 3]
        } else {
            self.limiter.step(target)
        };
        match self.mode {
            Mode::RampingDown if ramp_done => self.mode = Mode::Idle,
            Mode::LinkLossRamp { latched } if ramp_done => self.mode = Mode::Faulted { latched },
            _ => {}
        }

        let current_ref_a = [
            setpoint[0] * self.a_per_mt[0],
            setpoint[1] * self.a_per_mt[1],
            setpoint[2] * self.a_per_mt[2],
        ];
        let sense = self.config.current_sense;
        let current = if sense { measured_a } else { current_ref_a };
        // Idle is only ever entered at zero, and Faulted holds zero: neither
        // drives.
        let driving = matches!(
            self.mode,
            Mode::Holding { .. } | Mode::Program | Mode::RampingDown | Mode::LinkLossRamp { .. }
        );
        // The tracking check compares each coil with what it is due at now:
        // the current follows its setpoint a tick later (`current`), a lag
        // of one slew step that must not count against it.
        let [x, y, z] = &self.loops;
        let due_a = [
            x.due(current_ref_a[0]),
            y.due(current_ref_a[1]),
            z.due(current_ref_a[2]),
        ];
        let voltage_v = self.drive(driving, sense, current_ref_a, measured_a);
        self.current_a = current;

        let mut out = Output {
            setpoint_mt: setpoint,
            current_ref_a,
            voltage_v,
            drivers_enabled: driving,
        };
        if let Some(f) = self.supervisor.check(current, due_a, driving && sense) {
            self.raise(f, now);
            out = Output::default();
        }

        if self.telemetry_period > 0
            && now.saturating_sub(self.last_telemetry) >= self.telemetry_period
        {
            self.last_telemetry = now;
            let t = Telemetry {
                tick: now,
                state: self.state(),
                segment: self.sequencer.segment(),
                setpoint_mt: self.limiter.setpoint(),
                current_a: self.current_a,
            };
            self.outbox.telemetry(t);
        }
        out
    }
}

/// `s` cut to the first `L` bytes that end on a character boundary.
fn truncated<const L: usize>(s: &str) -> String<L> {
    let mut out = String::new();
    for c in s.chars() {
        if out.push(c).is_err() {
            break;
        }
    }
    out
}
