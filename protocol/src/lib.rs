//! The helmsman wire protocol, shared by the device firmware, the host and the
//! simulator: message types, framing (header + postcard + CRC-32 + COBS), the
//! per-axis field limits and the one limit check every side uses.
//!
//! `no_std`, no allocation, and no panic on any input: every decoder returns
//! an error for what it cannot accept. The byte-level format is specified in
//! `docs/protocol.md` at the repository root; the tests check every example
//! there against this crate.
//!
//! ```
//! use helmsman_protocol::{frame, HostMessage, MAX_FRAME_LEN};
//!
//! let mut wire = [0u8; MAX_FRAME_LEN];
//! let n = frame::encode(7, &HostMessage::Ping, &mut wire).unwrap();
//! let mut decoder = frame::Decoder::new();
//! let mut got = None;
//! for &b in &wire[..n] {
//!     if let Some(r) = decoder.push::<HostMessage>(b) {
//!         got = Some(r.unwrap());
//!     }
//! }
//! let frame = got.unwrap();
//! assert_eq!((frame.seq, frame.message), (7, HostMessage::Ping));
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![deny(
    clippy::indexing_slicing,
    clippy::panic,
    clippy::unwrap_used,
    clippy::expect_used
)]
#![cfg_attr(
    test,
    allow(
        clippy::indexing_slicing,
        clippy::panic,
        clippy::unwrap_used,
        clippy::expect_used
    )
)]

pub mod axis;
pub mod frame;
pub mod limits;
pub mod message;
pub mod segment;
pub mod waveform;

pub use axis::Axis;
pub use frame::{Frame, FrameError, MAX_FRAME_LEN};
pub use message::{
    DeviceMessage, Fault, FaultRecord, Field, HostMessage, Info, Kinds, NackReason, Start, State,
    Status, Telemetry,
};
pub use segment::Segment;
pub use waveform::{Shape, Waveform};

/// The version of the wire protocol, independent of the crate version.
///
/// It is the first byte of every frame and the argument of
/// [`HostMessage::Hello`]. A peer that speaks another version is answered
/// with [`NackReason::VersionMismatch`], never with a guess at its bytes.
/// Bump it whenever an existing encoding changes; appending an enum variant
/// at the end does not need a bump, reordering or removing one does.
///
/// Version 2 appended the timing, receive-error and further-fault counters
/// to [`Status`]. Version 3 answers a malformed payload of a known kind with
/// [`NackReason::MalformedMessage`] (version 2 said `UnknownMessage`) and
/// watches held all-zero waveforms with the link watchdog (version 2 let a
/// device hold them, drivers on, under a silent link for ever). Version 4
/// added the coil constant of each axis to [`Info`]
/// (`field_per_current_mt_per_a`), so that a host can turn currents into
/// fields. Version 5 feeds the link watchdog only with the frames that
/// command the device or keep its link ([`HostMessage::feeds_watchdog`]):
/// in version 4 a client that only asked for the device's status kept the
/// fields on after the host that set them had gone.
pub const PROTOCOL_VERSION: u8 = 5;
