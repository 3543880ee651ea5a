//! Hard limits of the rig and of the values a message may carry.
//!
//! The device enforces these whatever the host sends; the host checks the
//! same numbers with the same functions ([`crate::Waveform::check`],
//! [`crate::Segment::check`]) before anything leaves the PC.

/// Peak field per axis in mT: x 30, y 25, z 15. Indexed by [`crate::Axis::index`].
pub const FIELD_LIMIT_MT: [f32; 3] = [30.0, 25.0, 15.0];

/// Lowest frequency of a periodic waveform or ramp, in Hz (1 mHz).
pub const MIN_FREQUENCY_HZ: f32 = 0.001;

/// Highest frequency of a periodic waveform or ramp, in Hz.
///
/// Far above what an R-L coil pair follows (f_3dB ~ 12 Hz for the reference
/// rig), and low enough that a 10 kHz control tick samples it ten times a period.
pub const MAX_FREQUENCY_HZ: f32 = 1000.0;

/// Largest phase magnitude accepted, in degrees.
pub const MAX_PHASE_DEG: f32 = 360.0;

/// Longest single segment, in microseconds (one hour).
pub const MAX_SEGMENT_US: u32 = 3_600_000_000;

/// Most plays of one segment.
pub const MAX_REPEAT: u16 = 10_000;

/// Fastest telemetry subscription, in Hz.
pub const MAX_TELEMETRY_HZ: u16 = 1000;
