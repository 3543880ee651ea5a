//! A real device core (the firmware crate) behind an in-memory stream or a
//! pseudo-terminal, ticked in real time, with knobs for bad days.

#![allow(dead_code)]

use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use helmsman_firmware::{Config, Device, Identity};
use helmsman_protocol::{HostMessage, Info, MAX_FRAME_LEN};
use tokio::io::{AsyncReadExt, AsyncWriteExt, DuplexStream};

/// Tick rate of the test device: low enough to tick in real time cheaply.
pub const TICK_HZ: u32 = 1000;

/// Program capacity of the test device.
pub const CAPACITY: usize = 64;

/// The configuration of the test device.
pub fn config() -> Config {
    Config {
        tick_hz: TICK_HZ,
        ..Config::default()
    }
}

fn device() -> Device<CAPACITY> {
    Device::new(
        config(),
        Identity {
            firmware: "helmsman-test",
            version: "0.1.0",
            capabilities: Info::CAP_SIMULATED | Info::CAP_TELEMETRY | Info::CAP_START_AT_TICK,
        },
    )
}

/// Bad-day knobs.
#[derive(Default, Clone)]
pub struct Knobs {
    /// Frames from the host to swallow before the device sees them, by
    /// message kind name (`"Hello"`, `"ProgramCommit"`, ...), once each.
    pub drop_once: Vec<&'static str>,
    /// Stop answering (and reading) after this long.
    pub silent_after: Option<Duration>,
    /// Frames seen by the device, by kind, in order.
    pub seen: Arc<Mutex<Vec<String>>>,
}

fn kind(m: &HostMessage) -> String {
    let s = format!("{m:?}");
    s.split([' ', '{', '('])
        .next()
        .unwrap_or_default()
        .to_owned()
}

/// Splits host bytes into frames, drops the ones the knobs say, and feeds
/// the rest to the device.
struct Filter {
    partial: Vec<u8>,
    knobs: Knobs,
}

impl Filter {
    fn pass(&mut self, bytes: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        for &b in bytes {
            self.partial.push(b);
            if b != 0 {
                continue;
            }
            let frame = std::mem::take(&mut self.partial);
            let mut d = helmsman_protocol::frame::Decoder::new();
            let mut msg = None;
            for &x in &frame {
                if let Some(Ok(f)) = d.push::<HostMessage>(x) {
                    msg = Some(f.message);
                }
            }
            if let Some(m) = &msg {
                let k = kind(m);
                if let Some(i) = self.knobs.drop_once.iter().position(|d| *d == k) {
                    self.knobs.drop_once.remove(i);
                    continue;
                }
                self.knobs.seen.lock().unwrap().push(k);
            }
            out.extend_from_slice(&frame);
        }
        out
    }
}

/// Runs a device core behind an in-memory stream; returns the host's end.
/// The device stops when the host end is dropped.
pub fn memory_device(knobs: Knobs) -> DuplexStream {
    let (host, dev) = tokio::io::duplex(64 * 1024);
    tokio::spawn(async move {
        let (mut rd, mut wr) = tokio::io::split(dev);
        let mut device = device();
        let mut filter = Filter {
            partial: Vec::new(),
            knobs: knobs.clone(),
        };
        let t0 = Instant::now();
        let mut tick = 0u64;
        let mut current = [0f32; 3];
        let mut buf = [0u8; 1024];
        let mut period = tokio::time::interval(Duration::from_millis(1));
        loop {
            let silent = knobs.silent_after.is_some_and(|s| t0.elapsed() > s);
            tokio::select! {
                r = rd.read(&mut buf), if !silent => match r {
                    Ok(0) | Err(_) => return,
                    Ok(n) => {
                        let bytes = filter.pass(&buf[..n]);
                        device.receive(tick, &bytes);
                    }
                },
                _ = period.tick() => {}
            }
            let now = (t0.elapsed().as_secs_f64() * TICK_HZ as f64) as u64;
            while tick < now {
                tick += 1;
                current = device.tick(tick, current).current_ref_a;
            }
            let mut frame = [0u8; MAX_FRAME_LEN];
            while let Some(n) = device.pop_tx(&mut frame) {
                if silent {
                    continue;
                }
                if wr.write_all(&frame[..n]).await.is_err() {
                    return;
                }
            }
        }
    });
    host
}

/// A device core behind a pseudo-terminal, served by a plain thread.
pub struct PtyDevice {
    /// The slave's path, to open as a serial port.
    pub path: String,
    stop: Arc<AtomicBool>,
    /// Bytes the device has received from its port.
    received: Arc<AtomicUsize>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl PtyDevice {
    /// Opens a pty and serves a device on its master side.
    pub fn start() -> PtyDevice {
        let pty = nix::pty::openpty(None, None).expect("openpty");
        let path = nix::unistd::ttyname(&pty.slave)
            .expect("ttyname")
            .display()
            .to_string();
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let received = Arc::new(AtomicUsize::new(0));
        let counted = received.clone();
        let thread = std::thread::spawn(move || {
            // Keeping the slave open means the master never reads a hang-up
            // while the client reconnects between commands.
            let _slave = pty.slave;
            let master = std::fs::File::from(pty.master);
            let mut reader = master.try_clone().expect("clone master");
            let mut writer = master;
            let (tx, rx) = std::sync::mpsc::channel::<Vec<u8>>();
            std::thread::spawn(move || {
                let mut buf = [0u8; 1024];
                while let Ok(n @ 1..) = reader.read(&mut buf) {
                    if tx.send(buf[..n].to_vec()).is_err() {
                        return;
                    }
                }
            });
            let mut device = device();
            let t0 = Instant::now();
            let mut tick = 0u64;
            let mut current = [0f32; 3];
            while !s.load(Ordering::Relaxed) {
                while let Ok(bytes) = rx.try_recv() {
                    counted.fetch_add(bytes.len(), Ordering::Relaxed);
                    device.receive(tick, &bytes);
                }
                let now = (t0.elapsed().as_secs_f64() * TICK_HZ as f64) as u64;
                while tick < now {
                    tick += 1;
                    current = device.tick(tick, current).current_ref_a;
                }
                let mut frame = [0u8; MAX_FRAME_LEN];
                while let Some(n) = device.pop_tx(&mut frame) {
                    let _ = writer.write_all(&frame[..n]);
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        });
        PtyDevice {
            path,
            stop,
            received,
            thread: Some(thread),
        }
    }

    /// How many bytes the device has received so far: zero for a command
    /// refused before it opened the port. Bytes still in the pty are given
    /// a few of the device's 1 ms rounds to be counted first.
    pub fn bytes_received(&self) -> usize {
        std::thread::sleep(Duration::from_millis(20));
        self.received.load(Ordering::Relaxed)
    }
}

impl Drop for PtyDevice {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
