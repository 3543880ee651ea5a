//! A pseudo-terminal whose slave side is the rig's serial port.
//!
//! Linux pty behaviour this relies on: reading the master while no process
//! has the slave open fails with `EIO`; bytes written to the master then are
//! queued as *input of the next opener*. So while there is no peer the rig
//! drops what it would send instead of writing it, and a host that opens
//! the port later does not read a backlog of stale replies.

use std::io::{self, ErrorKind, Read as _, Write as _};

use std::os::fd::AsFd as _;
use std::time::Duration;

use nix::errno::Errno;
use nix::fcntl::OFlag;
use nix::pty::{grantpt, posix_openpt, ptsname_r, unlockpt, PtyMaster};
use nix::sys::termios::{self, SetArg};

use super::{Link, Read};

/// The master side of a pseudo-terminal.
pub struct Pty {
    master: PtyMaster,
    slave_path: String,
    peer: bool,
}

impl Pty {
    /// Opens a new pseudo-terminal and puts its slave side in raw mode, so
    /// that a client which does not configure the port still gets every
    /// byte unchanged (no echo, no line editing, no CR/LF mapping).
    pub fn open() -> io::Result<Pty> {
        let master = posix_openpt(OFlag::O_RDWR | OFlag::O_NOCTTY | OFlag::O_NONBLOCK)?;
        grantpt(&master)?;
        unlockpt(&master)?;
        let slave_path = ptsname_r(&master)?;
        {
            // The termios settings belong to the pty and outlive this fd.
            let slave = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .open(&slave_path)?;
            let mut t = termios::tcgetattr(&slave)?;
            termios::cfmakeraw(&mut t);
            termios::tcsetattr(&slave, SetArg::TCSANOW, &t)?;
        }
        Ok(Pty {
            master,
            slave_path,
            peer: false,
        })
    }

    /// The path a host opens, e.g. `/dev/pts/3`.
    pub fn slave_path(&self) -> &str {
        &self.slave_path
    }
}

impl Link for Pty {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<Read> {
        match self.master.read(buf) {
            Ok(0) => {
                self.peer = false;
                Ok(Read::NoPeer)
            }
            Ok(n) => {
                self.peer = true;
                Ok(Read::Data(n))
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                // The slave is open (else the read would have failed with EIO).
                self.peer = true;
                Ok(Read::Idle)
            }
            Err(e) if e.raw_os_error() == Some(Errno::EIO as i32) => {
                self.peer = false;
                Ok(Read::NoPeer)
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => Ok(Read::Idle),
            Err(e) => Err(e),
        }
    }

    fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        if !self.peer {
            return Ok(());
        }
        let mut rest = bytes;
        let mut spins = 0u32;
        while !rest.is_empty() {
            match self.master.write(rest) {
                Ok(n) => rest = &rest[n..],
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    // The host is not reading: wait briefly, then drop the
                    // frame rather than stall the control loop.
                    spins += 1;
                    if spins > 50 {
                        return Ok(());
                    }
                    std::thread::sleep(std::time::Duration::from_micros(100));
                }
                Err(e) if e.raw_os_error() == Some(Errno::EIO as i32) => {
                    self.peer = false;
                    return Ok(());
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    fn address(&self) -> String {
        self.slave_path.clone()
    }

    fn wait(&mut self, timeout: Duration) -> io::Result<()> {
        if self.peer {
            super::wait_readable(self.master.as_fd(), timeout)
        } else {
            // With no slave open the master reports a hang-up at once: poll
            // would not wait. A host that opens the port is seen at the
            // next pass, within `timeout`.
            std::thread::sleep(timeout);
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    fn read_until(p: &mut Pty, want: Read) -> Read {
        let mut buf = [0u8; 64];
        let deadline = Instant::now() + Duration::from_secs(5);
        loop {
            let r = p.read(&mut buf).unwrap();
            if r == want || matches!((r, want), (Read::Data(_), Read::Data(_))) {
                return r;
            }
            assert!(Instant::now() < deadline, "never saw {want:?}");
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    #[test]
    fn bytes_pass_unchanged_and_peer_loss_is_seen() {
        let mut p = Pty::open().unwrap();
        assert_eq!(read_until(&mut p, Read::NoPeer), Read::NoPeer);
        // Nothing written without a peer reaches a later opener.
        p.write(b"stale").unwrap();
        let mut host = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(p.slave_path())
            .unwrap();
        // Every byte value, including the ones a cooked tty would mangle.
        let all: Vec<u8> = (0..=255).collect();
        host.write_all(&all).unwrap();
        let mut got = Vec::new();
        let mut buf = [0u8; 512];
        let deadline = Instant::now() + Duration::from_secs(5);
        while got.len() < all.len() && Instant::now() < deadline {
            if let Read::Data(n) = p.read(&mut buf).unwrap() {
                got.extend_from_slice(&buf[..n]);
            }
        }
        assert_eq!(got, all);
        p.write(&all).unwrap();
        let mut back = vec![0u8; 256];
        host.read_exact(&mut back).unwrap();
        assert_eq!(back, all, "the stale bytes must not come first");
        drop(host);
        assert_eq!(read_until(&mut p, Read::NoPeer), Read::NoPeer);
    }
}
