//! Shared helpers of the end-to-end tests: a small synchronous protocol
//! client over a serial port ([`client::Client`]), launchers for the
//! backends the conformance suite runs against ([`backend`]), and, for the
//! QEMU image's safety tests, a client of QEMU's GDB stub ([`gdb`]) and
//! symbol lookup in the firmware image ([`elf`]).
//!
//! Every backend is reached the same way a board is: through a serial port
//! (a pty for QEMU and the simulator), so the suite tests the whole path
//! from bytes on a line to coil output and back.

pub mod backend;
pub mod client;
pub mod elf;
pub mod gdb;
pub mod paths;

pub use backend::{with_connected, Backend, HilSim, Qemu};
pub use client::Client;
