//! Every message of the protocol, in both directions.
//!
//! The enum variant order is the wire format (postcard writes the variant
//! index as the first payload byte, the frame's *kind*): variants are only
//! ever appended, never reordered or removed.

use heapless::String;
use serde::{Deserialize, Serialize};

use crate::{Axis, Segment, Waveform};

/// The message enum of one direction, and how many kinds it has: a
/// receiver tells an unknown message (its kind is not one of these) from a
/// malformed one (a known kind whose fields do not decode).
pub trait Kinds {
    /// Kinds `0 .. KINDS` are known.
    const KINDS: u32;
}

impl Kinds for HostMessage {
    const KINDS: u32 = 13;
}

impl HostMessage {
    /// The kind of [`HostMessage::EmergencyStop`], and its whole payload. It
    /// has been 8 since the first version and is kept in every later one,
    /// so that a device executes an emergency stop from a host of any
    /// version (`docs/protocol.md` §2).
    pub const EMERGENCY_STOP_KIND: u8 = 8;

    /// Whether this message, received intact, feeds the device's link
    /// watchdog (`docs/protocol.md` §4): the commands and
    /// [`HostMessage::Heartbeat`] do; the four that only ask
    /// ([`HostMessage::Hello`], [`HostMessage::Ping`],
    /// [`HostMessage::GetStatus`], [`HostMessage::Subscribe`]) do not, so
    /// that a client that only watches the device (a monitor, a status
    /// poll) does not keep on a field whose host has gone.
    pub fn feeds_watchdog(&self) -> bool {
        !matches!(
            self,
            HostMessage::Hello { .. }
                | HostMessage::Ping
                | HostMessage::GetStatus
                | HostMessage::Subscribe { .. }
        )
    }
}

impl Kinds for DeviceMessage {
    const KINDS: u32 = 6;
}

impl DeviceMessage {
    /// The kind of [`DeviceMessage::Ack`], and its whole payload. It has
    /// been 0 since the first version and is kept in every later one, so
    /// that a host knows a device of another version executed its
    /// emergency stop (`docs/protocol.md` §2).
    pub const ACK_KIND: u8 = 0;
}

/// A message from the host to the device.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum HostMessage {
    /// Opens a session; answered by [`DeviceMessage::Info`], or by
    /// [`NackReason::VersionMismatch`] when `version` is not the device's.
    Hello {
        /// The host's [`crate::PROTOCOL_VERSION`].
        version: u8,
    },
    /// Answered by [`DeviceMessage::Ack`]; measures the round trip.
    Ping,
    /// Replaces the output with these three waveforms, applied atomically on
    /// one tick and held until the next command. Refused whole if any axis is
    /// out of limits.
    SetWaveforms {
        /// Waveforms of x, y and z.
        axes: [Waveform; 3],
    },
    /// Starts uploading program `id` of `segments` segments whose
    /// [`crate::segment::program_checksum`] is `checksum`. Discards any
    /// earlier upload that was not committed.
    ProgramBegin {
        /// The program's identifier, chosen by the host.
        id: u32,
        /// Number of segments that will follow.
        segments: u16,
        /// Checksum of all segments in index order.
        checksum: u32,
    },
    /// One segment of the program being uploaded. Segments may arrive in
    /// any order and be sent again; each index is stored once.
    ProgramSegment {
        /// Position of the segment in the program, from 0.
        index: u16,
        /// The segment.
        segment: Segment,
    },
    /// Ends the upload of program `id`: every segment must be present and the
    /// checksum must match, or the program is discarded and refused.
    ProgramCommit {
        /// The program being committed.
        id: u32,
    },
    /// Runs the stored program `id`.
    Run {
        /// The program to run.
        id: u32,
        /// When to start.
        start: Start,
    },
    /// Controlled stop: ramps every axis to zero within the slew limits.
    Stop,
    /// Zero output now, and latch [`Fault::EmergencyStop`] until
    /// [`HostMessage::ClearFault`]. Overtakes anything queued.
    EmergencyStop,
    /// Clears a latched fault; the device returns to idle with zero output.
    ClearFault,
    /// Answered by [`DeviceMessage::Status`].
    GetStatus,
    /// Sends [`DeviceMessage::Telemetry`] at `rate_hz` (0 stops it).
    Subscribe {
        /// Telemetry rate in Hz, `0..=MAX_TELEMETRY_HZ`.
        rate_hz: u16,
    },
    /// Keeps the link watchdog fed while nothing else is sent.
    Heartbeat,
}

/// When a program starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Start {
    /// On the next tick.
    Now,
    /// On this device tick (refused if it has passed).
    AtTick(u64),
}

/// A message from the device to the host.
///
/// Replies (`Ack`, `Nack`, `Info`, `Status`) carry the sequence number of the
/// request they answer; events (`Telemetry`, `Fault`) carry the device's own
/// event counter, so that gaps can be counted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum DeviceMessage {
    /// The request was accepted (and, for a command, executed).
    Ack,
    /// The request was refused; nothing changed.
    Nack(NackReason),
    /// The answer to [`HostMessage::Hello`].
    Info(Info),
    /// The answer to [`HostMessage::GetStatus`].
    Status(Status),
    /// A periodic sample, while subscribed.
    Telemetry(Telemetry),
    /// A fault was latched.
    Fault(FaultRecord),
}

/// Why the device refused a request.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum NackReason {
    /// The frame's kind (its first payload byte) is not one this firmware
    /// knows.
    UnknownMessage,
    /// The peer speaks another protocol version.
    VersionMismatch {
        /// The device's [`crate::PROTOCOL_VERSION`].
        device: u8,
    },
    /// The request does not fit the current state of an exchange: a segment
    /// or commit without a matching `ProgramBegin`, a segment index past the
    /// announced count, a start tick in the past.
    BadSequence,
    /// A waveform's peak is above the axis limit.
    LimitExceeded {
        /// The axis.
        axis: Axis,
        /// The waveform's peak in mT.
        requested_mt: f32,
        /// The limit in mT.
        limit_mt: f32,
    },
    /// The bound on |B| over all three axes is above the device's limit.
    MagnitudeExceeded {
        /// The bound in mT.
        requested_mt: f32,
        /// The limit in mT.
        limit_mt: f32,
    },
    /// A sine or ramp is steeper than the axis slew limit.
    SlewExceeded {
        /// The axis.
        axis: Axis,
        /// The waveform's steepest slope in mT/s.
        requested_mt_per_s: f32,
        /// The limit in mT/s.
        limit_mt_per_s: f32,
    },
    /// A value is not a finite number or is out of its range.
    InvalidValue {
        /// Which value.
        field: Field,
        /// On which axis, for waveform values.
        axis: Option<Axis>,
    },
    /// The program has more segments than the device stores.
    ProgramTooLarge {
        /// The most segments the device stores.
        capacity: u16,
    },
    /// The segments received do not have the announced checksum.
    ChecksumMismatch {
        /// The checksum announced in `ProgramBegin`.
        expected: u32,
        /// The checksum of what arrived.
        computed: u32,
    },
    /// A commit came before every segment had arrived.
    IncompleteProgram {
        /// The first missing segment index.
        missing: u16,
    },
    /// No committed program has this id.
    NoProgram {
        /// The id asked for.
        id: u32,
    },
    /// The device cannot do this now (e.g. an upload while a program runs).
    Busy,
    /// A fault is latched; clear it first.
    Faulted {
        /// The latched fault.
        fault: Fault,
    },
    /// The frame was intact and its kind is known, but the payload is not
    /// that message: a field missing (truncated), a field out of its
    /// encoding (an enum variant that does not exist, a bad varint), or
    /// bytes left over after the message.
    MalformedMessage,
}

/// A value named in [`NackReason::InvalidValue`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Field {
    /// `Waveform::amplitude_mt`.
    Amplitude,
    /// `Waveform::offset_mt`.
    Offset,
    /// `Waveform::frequency_hz`.
    Frequency,
    /// `Waveform::phase_deg`.
    Phase,
    /// The duty cycle of a square wave.
    Duty,
    /// `Segment::duration_us`.
    Duration,
    /// `Segment::repeat`.
    Repeat,
    /// The segment count of `ProgramBegin`.
    SegmentCount,
    /// The index of `ProgramSegment`.
    SegmentIndex,
    /// The rate of `Subscribe`.
    TelemetryRate,
}

/// The device's description of itself, the answer to `Hello`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Info {
    /// Firmware name, e.g. `helmsman-qemu` or `helmsman-sim`.
    pub firmware: String<24>,
    /// Firmware version (semver).
    pub firmware_version: String<16>,
    /// The device's [`crate::PROTOCOL_VERSION`].
    pub protocol_version: u8,
    /// Peak field per axis in mT.
    pub limits_mt: [f32; 3],
    /// Slew limit per axis in mT/s.
    pub slew_mt_per_s: [f32; 3],
    /// The coil constant of each axis, mT per A: the field at the centre
    /// per ampere of coil current, as the device is configured. With it a
    /// host turns the telemetry's currents into the field they make
    /// (measured where [`Info::CAP_CURRENT_SENSE`] is set).
    pub field_per_current_mt_per_a: [f32; 3],
    /// Limit on |B| in mT, if the device enforces one.
    pub magnitude_limit_mt: Option<f32>,
    /// Control ticks per second.
    pub tick_hz: u32,
    /// Most segments in one program.
    pub program_capacity: u16,
    /// Link watchdog timeout in milliseconds.
    pub watchdog_ms: u32,
    /// Capability bits, see [`Info::CAP_SIMULATED`] and its siblings.
    pub capabilities: u32,
}

impl Info {
    /// The backend is a simulation, not coils.
    pub const CAP_SIMULATED: u32 = 1 << 0;
    /// Coil currents are measured (otherwise telemetry reports the setpoint current).
    pub const CAP_CURRENT_SENSE: u32 = 1 << 1;
    /// Telemetry subscription is supported.
    pub const CAP_TELEMETRY: u32 = 1 << 2;
    /// Programs can be started at a given tick.
    pub const CAP_START_AT_TICK: u32 = 1 << 3;
}

/// What the device is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum State {
    /// Zero output, nothing queued.
    Idle,
    /// Holding the waveforms of the last `SetWaveforms`.
    Holding,
    /// A program waits for its start tick.
    Armed,
    /// A program runs.
    Running,
    /// Ramping down to zero after `Stop`, a program's end or link loss.
    RampingDown,
    /// A fault is latched; output is zero.
    Faulted,
}

/// A latched fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Fault {
    /// `EmergencyStop` was received.
    EmergencyStop,
    /// No host traffic within the watchdog timeout; the fields were ramped down.
    LinkLost,
    /// A coil current exceeded its limit.
    Overcurrent {
        /// The axis.
        axis: Axis,
    },
    /// The I²R thermal estimate of a coil exceeded its limit.
    OverTemperature {
        /// The axis.
        axis: Axis,
    },
    /// The measured current did not follow its setpoint (open coil, stuck driver).
    TrackingError {
        /// The axis.
        axis: Axis,
    },
    /// The control ticks fell behind their timer by more than the device's
    /// bound: the loop no longer runs at its rate.
    TickOverrun,
}

/// A fault and the tick on which it latched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FaultRecord {
    /// The fault.
    pub fault: Fault,
    /// The device tick on which it latched.
    pub tick: u64,
}

/// The answer to `GetStatus`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Status {
    /// Device tick now.
    pub tick: u64,
    /// What the device is doing.
    pub state: State,
    /// The latched fault, if any.
    pub fault: Option<FaultRecord>,
    /// The committed program, if any.
    pub program: Option<u32>,
    /// The running segment, if a program runs.
    pub segment: Option<u16>,
    /// Field setpoint per axis in mT (after limits and slew).
    pub setpoint_mt: [f32; 3],
    /// Coil current per axis in A.
    pub current_a: [f32; 3],
    /// Estimated coil temperature rise per axis in K.
    pub temperature_rise_k: [f32; 3],
    /// Faults reported while `fault` was already latched (the first fault's
    /// record is kept; these are only counted), saturating.
    pub further_faults: u32,
    /// Timer ticks pending beyond the one being run, at the last tick.
    pub tick_backlog: u32,
    /// The largest `tick_backlog` since the previous `GetStatus` (this
    /// answer's included): how late the control ticks ran at worst.
    pub worst_tick_backlog: u32,
    /// Bytes the device's receiver lost because it was not read in time,
    /// since power-on (as counted by the board).
    pub rx_overflows: u32,
    /// Bytes received with a framing, parity or noise error, since
    /// power-on (as counted by the board).
    pub rx_errors: u32,
}

/// A periodic sample sent while subscribed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Telemetry {
    /// Device tick of the sample.
    pub tick: u64,
    /// What the device is doing.
    pub state: State,
    /// The running segment, if a program runs.
    pub segment: Option<u16>,
    /// Field setpoint per axis in mT (after limits and slew).
    pub setpoint_mt: [f32; 3],
    /// Coil current per axis in A.
    pub current_a: [f32; 3],
}
