//! The client's errors, layered: the link failed, or the device said no.

use std::time::Duration;

use helmsman_protocol::{DeviceMessage, NackReason};

use crate::explain;

/// Why the link to the device failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// The other end went away: end of stream, `BrokenPipe`, `EIO`, or a
    /// reset. On a serial port: unplugged, or the simulator exited.
    #[error("the device disconnected ({0})")]
    Disconnected(String),
    /// A request got no reply, even after retransmission.
    #[error("no reply to {request} after {attempts} attempts over {waited:?}")]
    Timeout {
        /// The request, e.g. `ProgramCommit`.
        request: &'static str,
        /// How many times it was sent.
        attempts: u32,
        /// How long was waited in all.
        waited: Duration,
    },
    /// Nothing at all came from the device for this long while connected,
    /// heartbeats included.
    #[error("the device went silent: nothing received for {0:?}")]
    Silent(Duration),
    /// Reading or writing the stream failed for another reason.
    #[error("link I/O error: {0}")]
    Io(String),
    /// A message too large for one frame (a bug on this side).
    #[error("cannot frame the request: {0}")]
    Encode(String),
}

/// An error of a [`crate::client::Client`] call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The link failed; nothing can be said about what the device did.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The device refused the request; nothing changed on the device.
    #[error("the device refused: {}", explain::nack(.0))]
    Refused(NackReason),
    /// The request was refused on this side before anything was sent,
    /// for the same reason the device would give.
    #[error("refused before sending: {}", explain::nack(.0))]
    Rejected(NackReason),
    /// The device speaks another protocol version.
    #[error("the device speaks protocol version {device}, this host speaks {host}")]
    VersionMismatch {
        /// The device's version.
        device: u8,
        /// This host's version.
        host: u8,
    },
    /// The device's `Info` carries a value no device can have; the host
    /// would compute nonsense from it (a coil constant of zero or NaN turns
    /// every current into an infinite or NaN field), so it does not connect.
    #[error("the device's Info is invalid: {field} is {value}, {expected}")]
    InvalidInfo {
        /// The field and element, e.g. `field_per_current_mt_per_a[y]`.
        field: String,
        /// The value the device sent.
        value: f32,
        /// What a valid value is, e.g. `it must be finite and positive (mT/A)`.
        expected: &'static str,
    },
    /// The device answered with a message that does not answer the request.
    #[error("unexpected reply to {request}: {reply:?}")]
    Unexpected {
        /// The request.
        request: &'static str,
        /// What came back.
        reply: Box<DeviceMessage>,
    },
}

impl Error {
    /// The refusal reason, whether the device or this host refused.
    pub fn refusal(&self) -> Option<&NackReason> {
        match self {
            Error::Refused(r) | Error::Rejected(r) => Some(r),
            _ => None,
        }
    }

    /// Whether the link failed (as opposed to a refusal).
    pub fn is_link(&self) -> bool {
        matches!(self, Error::Link(_))
    }
}
