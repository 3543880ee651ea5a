//! Shared helpers of the end-to-end tests: a small synchronous protocol
//! client over a serial port ([`client::Client`]) and launchers for the
//! backends the conformance suite runs against ([`backend`]).
//!
//! Every backend is reached the same way a board is: through a serial port
//! (a pty for QEMU and the simulator), so the suite tests the whole path
//! from bytes on a line to coil output and back.

pub mod backend;
pub mod client;
pub mod paths;

pub use backend::{with_connected, Backend, HilSim, Qemu};
pub use client::Client;
