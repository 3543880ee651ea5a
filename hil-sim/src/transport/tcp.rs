//! A TCP listener that serves one host at a time.

use std::io::{self, ErrorKind, Read as _, Write as _};
use std::net::{TcpListener, TcpStream};
use std::os::fd::AsFd as _;
use std::time::Duration;

use super::{Link, Read};

/// A TCP port that accepts one connection at a time; a new connection
/// replaces a closed one.
pub struct Tcp {
    listener: TcpListener,
    stream: Option<TcpStream>,
}

impl Tcp {
    /// Listens on `addr` (e.g. `127.0.0.1:7000`; port 0 picks a free one).
    pub fn bind(addr: &str) -> io::Result<Tcp> {
        let listener = TcpListener::bind(addr)?;
        listener.set_nonblocking(true)?;
        Ok(Tcp {
            listener,
            stream: None,
        })
    }

    fn accept(&mut self) -> io::Result<()> {
        if self.stream.is_none() {
            match self.listener.accept() {
                Ok((s, _)) => {
                    s.set_nonblocking(true)?;
                    // Frames are small: never wait for Nagle.
                    s.set_nodelay(true)?;
                    self.stream = Some(s);
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

impl Link for Tcp {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<Read> {
        self.accept()?;
        let Some(s) = self.stream.as_mut() else {
            return Ok(Read::NoPeer);
        };
        match s.read(buf) {
            Ok(0) => {
                self.stream = None;
                Ok(Read::NoPeer)
            }
            Ok(n) => Ok(Read::Data(n)),
            Err(e) if e.kind() == ErrorKind::WouldBlock || e.kind() == ErrorKind::Interrupted => {
                Ok(Read::Idle)
            }
            Err(_) => {
                self.stream = None;
                Ok(Read::NoPeer)
            }
        }
    }

    fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        let Some(s) = self.stream.as_mut() else {
            return Ok(());
        };
        // The socket buffer holds far more than one frame; a host that stops
        // reading long enough to fill it has gone, so the frame is dropped.
        match s.write_all(bytes) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == ErrorKind::WouldBlock => Ok(()),
            Err(_) => {
                self.stream = None;
                Ok(())
            }
        }
    }

    fn wait(&mut self, timeout: Duration) -> io::Result<()> {
        match &self.stream {
            Some(s) => super::wait_readable(s.as_fd(), timeout),
            // A pending connection makes the listener readable.
            None => super::wait_readable(self.listener.as_fd(), timeout),
        }
    }

    fn address(&self) -> String {
        self.listener
            .local_addr()
            .map(|a| a.to_string())
            .unwrap_or_default()
    }
}
