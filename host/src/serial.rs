//! Serial ports (and pseudo-terminals) as async byte streams.
//!
//! The port is driven by two plain threads bridged to a tokio duplex
//! stream, so the client sees an ordinary `AsyncRead + AsyncWrite` and the
//! serial quirks stay here:
//!
//! - a read that times out is not an error: the reader polls every 50 ms so
//!   it notices when the client has gone;
//! - `Ok(0)`, `BrokenPipe` and `EIO` all mean the other end is gone, but
//!   serialport reports `BrokenPipe` on a hang-up even while received bytes
//!   are still buffered, so those are drained with a plain `read(2)` first;
//! - opening a port another program holds fails at once (serialport takes
//!   an exclusive `flock`): reported as [`OpenError::Busy`].

use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt, DuplexStream};

/// Default baud rate (ignored by a pty).
pub const DEFAULT_BAUD: u32 = 115_200;

/// Why a port could not be opened.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum OpenError {
    /// No such port.
    #[error("no serial port {0}; list the ports with `helmsman ports`")]
    NotFound(String),
    /// Another program holds the port.
    #[error("serial port {0} is in use by another program; close it and retry")]
    Busy(String),
    /// No permission to open the port.
    #[error("no permission to open {0}; add your user to the `dialout` group (or run with access to the port)")]
    PermissionDenied(String),
    /// The path is not a terminal device: a regular file, a directory, or
    /// a device such as `/dev/null`.
    #[error("{port} is not a serial port ({what}); give the device's port, e.g. /dev/ttyACM0 (`helmsman ports` lists them)")]
    NotSerial {
        /// The path.
        port: String,
        /// What it is instead.
        what: &'static str,
    },
    /// Anything else.
    #[error("cannot open serial port {port}: {reason}")]
    Other {
        /// The port.
        port: String,
        /// What the OS said.
        reason: String,
    },
}

/// What is known about one serial port.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PortDescription {
    /// The device path, e.g. `/dev/ttyACM0`.
    pub path: String,
    /// `usb`, `pci`, `bluetooth` or `unknown`.
    pub kind: String,
    /// USB vendor and product ids as `vvvv:pppp`, for USB ports.
    pub usb_id: Option<String>,
    /// Manufacturer, product and serial number, where the port reports them.
    pub details: Option<String>,
}

/// The serial ports the OS reports. Pseudo-terminals are not listed (pass
/// their path to `--port` directly).
pub fn ports() -> Result<Vec<PortDescription>, String> {
    let list = serialport::available_ports().map_err(|e| e.to_string())?;
    Ok(list
        .into_iter()
        .map(|p| {
            let (kind, usb_id, details) = match p.port_type {
                serialport::SerialPortType::UsbPort(u) => {
                    let details: Vec<String> = [u.manufacturer, u.product, u.serial_number]
                        .into_iter()
                        .flatten()
                        .collect();
                    (
                        "usb",
                        Some(format!("{:04x}:{:04x}", u.vid, u.pid)),
                        (!details.is_empty()).then(|| details.join(", ")),
                    )
                }
                serialport::SerialPortType::PciPort => ("pci", None, None),
                serialport::SerialPortType::BluetoothPort => ("bluetooth", None, None),
                serialport::SerialPortType::Unknown => ("unknown", None, None),
            };
            PortDescription {
                path: p.port_name,
                kind: kind.to_owned(),
                usb_id,
                details,
            }
        })
        .collect())
}

fn open_error(path: &str, e: serialport::Error) -> OpenError {
    use serialport::ErrorKind as K;
    match e.kind() {
        K::NoDevice if e.description.contains("lock") || e.description.contains("busy") => {
            OpenError::Busy(path.to_owned())
        }
        K::Io(std::io::ErrorKind::NotFound) => OpenError::NotFound(path.to_owned()),
        K::Io(std::io::ErrorKind::PermissionDenied) => OpenError::PermissionDenied(path.to_owned()),
        K::NoDevice if !std::path::Path::new(path).exists() => OpenError::NotFound(path.to_owned()),
        // serialport reports the ioctl a non-terminal refuses as "Not a
        // typewriter", which says nothing to a user.
        _ if e.description == nix::errno::Errno::ENOTTY.desc() => OpenError::NotSerial {
            port: path.to_owned(),
            what: "a device that is not a terminal",
        },
        K::NoDevice => OpenError::Busy(path.to_owned()),
        _ => OpenError::Other {
            port: path.to_owned(),
            reason: e.to_string(),
        },
    }
}

/// What a path is when its type alone shows it cannot be a serial port.
fn not_a_terminal(meta: &std::fs::Metadata) -> Option<&'static str> {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_char_device() {
        None
    } else if t.is_file() {
        Some("a regular file")
    } else if t.is_dir() {
        Some("a directory")
    } else if t.is_fifo() {
        Some("a pipe")
    } else if t.is_socket() {
        Some("a socket")
    } else if t.is_block_device() {
        Some("a block device")
    } else {
        Some("not a character device")
    }
}

/// Opens `path` and returns an async stream of its bytes. Must be called
/// inside a tokio runtime (the bridge threads use its handle).
pub fn open(path: &str, baud: u32) -> Result<DuplexStream, OpenError> {
    let meta = std::fs::metadata(path).map_err(|_| OpenError::NotFound(path.to_owned()))?;
    if let Some(what) = not_a_terminal(&meta) {
        return Err(OpenError::NotSerial {
            port: path.to_owned(),
            what,
        });
    }
    let port = serialport::new(path, baud)
        .timeout(Duration::from_millis(50))
        .open_native()
        .map_err(|e| open_error(path, e))?;
    let writer_port = port.try_clone_native().map_err(|e| open_error(path, e))?;
    let (near, far) = tokio::io::duplex(64 * 1024);
    let (mut far_rd, mut far_wr) = tokio::io::split(far);
    let handle = tokio::runtime::Handle::current();
    let done = Arc::new(AtomicBool::new(false));

    let rx_gone = Arc::new(tokio::sync::Notify::new());
    let (h, d, gone) = (handle.clone(), done.clone(), rx_gone.clone());
    std::thread::Builder::new()
        .name(format!("serial-rx {path}"))
        .spawn(move || {
            let mut port = port;
            let mut buf = [0u8; 1024];
            while !d.load(Ordering::Relaxed) {
                match port.read(&mut buf) {
                    Ok(0) => break,
                    Ok(n) => {
                        if h.block_on(far_wr.write_all(&buf[..n])).is_err() {
                            break;
                        }
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(_) => {
                        // Gone (BrokenPipe, EIO, ...): hand over what is
                        // still buffered before ending the stream.
                        let fd = port.as_raw_fd();
                        let mut tail = [0u8; 1024];
                        while let Ok(n @ 1..) = nix::unistd::read(fd, &mut tail) {
                            if h.block_on(far_wr.write_all(&tail[..n])).is_err() {
                                break;
                            }
                        }
                        break;
                    }
                }
            }
            d.store(true, Ordering::Relaxed);
            // `notify_one` keeps a permit if the writer is not waiting yet.
            gone.notify_one();
            // Dropping `far_wr` ends the client's read side: Ok(0).
        })
        .map_err(|e| OpenError::Other {
            port: path.to_owned(),
            reason: e.to_string(),
        })?;

    std::thread::Builder::new()
        .name(format!("serial-tx {path}"))
        .spawn(move || {
            let mut port = writer_port;
            let mut buf = [0u8; 1024];
            loop {
                // No tokio timer here: this thread may outlive the
                // runtime's shutdown, and a timer made then panics. The
                // reader thread wakes us instead when the port is gone.
                let n = match handle.block_on(async {
                    tokio::select! {
                        r = far_rd.read(&mut buf) => Some(r),
                        _ = rx_gone.notified() => None,
                    }
                }) {
                    None | Some(Ok(0)) | Some(Err(_)) => break,
                    Some(Ok(n)) => n,
                };
                if port.write_all(&buf[..n]).is_err() || port.flush().is_err() {
                    break;
                }
            }
            done.store(true, Ordering::Relaxed);
        })
        .map_err(|e| OpenError::Other {
            port: path.to_owned(),
            reason: e.to_string(),
        })?;
    Ok(near)
}
