//! The link's floor: the same round trips to a thread that echoes the bytes
//! back and does nothing else, over a fresh pseudo-terminal pair and over
//! TCP on the loopback. Measured beside `hil-sim serve` in the same run, it
//! says how much of a round trip is the kernel's transport and the
//! scheduler's wake-ups on this machine at this moment, and how much is
//! the simulator.

use std::fs::File;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::time::Instant;

use anyhow::{Context as _, Result};
use nix::sys::termios::{self, SetArg};

/// Bytes per round trip: an encoded `Ping` frame is about this long.
const LEN: usize = 8;

/// `pings` round trips (after `warm_up`) of [`LEN`] bytes over a pty pair
/// in raw mode, to an echo thread on the slave side; µs, sorted.
pub fn over_pty(warm_up: usize, pings: usize) -> Result<Vec<f64>> {
    let pty = nix::pty::openpty(None, None).context("cannot open a pty pair")?;
    for fd in [&pty.master, &pty.slave] {
        let mut t = termios::tcgetattr(fd).context("cannot read the pty's mode")?;
        termios::cfmakeraw(&mut t);
        termios::tcsetattr(fd, SetArg::TCSANOW, &t).context("cannot set the pty raw")?;
    }
    let slave = File::from(pty.slave);
    let master = File::from(pty.master);
    let echo = std::thread::spawn(move || echo(slave));
    let rtt = round_trips(master, warm_up, pings);
    // The echo thread ends when the master closes (EIO on the slave).
    let _ = echo.join();
    rtt
}

/// The same over TCP on the loopback, without Nagle's delay.
pub fn over_tcp(warm_up: usize, pings: usize) -> Result<Vec<f64>> {
    let listener = TcpListener::bind("127.0.0.1:0").context("cannot listen on the loopback")?;
    let addr = listener.local_addr()?;
    let echo = std::thread::spawn(move || -> std::io::Result<()> {
        let (peer, _) = listener.accept()?;
        peer.set_nodelay(true)?;
        echo(peer);
        Ok(())
    });
    let stream = TcpStream::connect(addr).context("cannot connect on the loopback")?;
    stream.set_nodelay(true)?;
    let rtt = round_trips(stream, warm_up, pings);
    let _ = echo.join();
    rtt
}

/// Writes back whatever arrives until the other end closes.
fn echo(mut io: impl Read + Write) {
    let mut buf = [0u8; 64];
    while let Ok(n) = io.read(&mut buf) {
        if n == 0 || io.write_all(&buf[..n]).is_err() {
            break;
        }
    }
}

fn round_trips(mut io: impl Read + Write, warm_up: usize, pings: usize) -> Result<Vec<f64>> {
    let out = [0x5au8; LEN];
    let mut back = [0u8; LEN];
    let mut rtt = Vec::with_capacity(pings);
    for i in 0..warm_up + pings {
        let t = Instant::now();
        io.write_all(&out).context("echo: write")?;
        io.read_exact(&mut back).context("echo: read")?;
        if i >= warm_up {
            rtt.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    rtt.sort_by(f64::total_cmp);
    Ok(rtt)
}
