//! Transports that carry the protocol between a host and the simulated rig:
//! a real pseudo-terminal ([`pty`]), TCP ([`tcp`]), and the rig's own
//! in-process byte interface (`Rig::receive` / `Rig::pop_tx`) for fast tests.

pub mod pty;
pub mod tcp;

use std::io;
use std::os::fd::BorrowedFd;
use std::time::Duration;

use nix::errno::Errno;
use nix::poll::{ppoll, PollFd, PollFlags};
use nix::sys::time::TimeSpec;

/// What one non-blocking read of a link gave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Read {
    /// This many bytes were read into the buffer.
    Data(usize),
    /// A peer is there but sent nothing.
    Idle,
    /// No peer is connected (never was, or it closed the port).
    NoPeer,
}

/// A byte link to at most one host at a time, polled without blocking.
pub trait Link {
    /// Reads what has arrived, without blocking.
    fn read(&mut self, buf: &mut [u8]) -> io::Result<Read>;
    /// Writes a whole frame, or drops it when no peer is connected (a UART
    /// with nothing on the other end loses bytes the same way).
    fn write(&mut self, bytes: &[u8]) -> io::Result<()>;
    /// Where a host connects, e.g. `/dev/pts/3` or `127.0.0.1:7000`.
    fn address(&self) -> String;
    /// Waits until bytes (or a new host) may have arrived, or `timeout` has
    /// passed, whichever is first: the serve loop's idle wait, so that a
    /// request is seen when it arrives rather than after a blind sleep.
    fn wait(&mut self, timeout: Duration) -> io::Result<()>;
}

/// Waits up to `timeout` for `fd` to become readable (or hung up).
fn wait_readable(fd: BorrowedFd<'_>, timeout: Duration) -> io::Result<()> {
    let mut fds = [PollFd::new(fd, PollFlags::POLLIN)];
    match ppoll(&mut fds, Some(TimeSpec::from_duration(timeout)), None) {
        Ok(_) | Err(Errno::EINTR) => Ok(()),
        Err(e) => Err(e.into()),
    }
}
