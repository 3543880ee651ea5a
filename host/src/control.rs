//! The control socket of a process that holds a port.
//!
//! A serial port admits one program at a time, so while `helmsman run` or
//! `helmsman set` holds it, a second terminal cannot open it to stop the
//! rig. The holder listens on a Unix domain socket named after the port
//! ([`socket_path`]): `stop`, `estop` and `status` there are forwarded over
//! the holder's own link and answered with the device's reply, and
//! `monitor` receives the telemetry the holder receives.
//!
//! The wire is one JSON object a line, at most [`MAX_LINE`] bytes: the
//! second terminal sends one [`Request`], the holder answers one [`Reply`],
//! and after [`Reply::Monitoring`] sends [`Feed`] lines until it ends.
//!
//! The socket is made `0600` in a directory only its user can enter, and
//! the holder answers only peers of its own user. A socket left by a killed
//! holder answers no connection: the next holder replaces it.

use std::io;
use std::os::unix::fs::{DirBuilderExt, FileTypeExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use helmsman_protocol::{State, Status};
use serde::{Deserialize, Serialize};
use tokio::io::{AsyncBufRead, AsyncBufReadExt, AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::net::unix::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::{UnixListener, UnixStream};
use tokio::sync::{broadcast, mpsc, watch};
use tokio::task::JoinHandle;

use crate::client::{Client, Event};

/// The longest line either side accepts, bytes (a request is a few dozen,
/// a status a few hundred).
pub const MAX_LINE: usize = 16 * 1024;

/// How long the holder waits for a request line after a connection.
const REQUEST_TIMEOUT: Duration = Duration::from_secs(5);

/// How long a requester waits for the holder's answer: a stop waits for the
/// ramp-down, which the holder bounds by [`SETTLE_TIMEOUT`].
const REPLY_TIMEOUT: Duration = Duration::from_secs(15);

/// The longest wait for the device to be idle after a stop.
const SETTLE_TIMEOUT: Duration = Duration::from_secs(5);

/// How many feed lines a slow monitor may fall behind before its samples
/// are dropped (and counted) rather than held: the run never waits for it.
const FEED_BACKLOG: usize = 256;

/// What a second terminal asks of the holder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "request", rename_all = "lowercase")]
pub enum Request {
    /// A controlled stop; answered once the device is idle.
    Stop,
    /// An emergency stop, sent at once.
    Estop,
    /// The device's status.
    Status,
    /// The telemetry the holder receives, from now on.
    Monitor,
}

impl Request {
    /// The command's name, as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Request::Stop => "stop",
            Request::Estop => "estop",
            Request::Status => "status",
            Request::Monitor => "monitor",
        }
    }
}

/// The holder's answer to a [`Request`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reply {
    /// The request went to the device, which accepted it; its status after.
    Done {
        /// The holder, e.g. `helmsman run (pid 4242)`.
        holder: String,
        /// The device's status after the request.
        status: Box<Status>,
    },
    /// A monitor was accepted: [`Feed`] lines follow.
    Monitoring {
        /// The holder.
        holder: String,
    },
    /// The request failed.
    Failed {
        /// The holder.
        holder: String,
        /// What went wrong, in words.
        error: String,
        /// Whether the link to the device failed (else the device, or
        /// the holder, refused).
        link: bool,
    },
}

/// A line of a monitor's feed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Feed {
    /// A telemetry sample.
    Sample(MonitorSample),
    /// The holder is ending; nothing follows.
    End {
        /// How its command ended, in words.
        why: String,
    },
}

/// One telemetry sample as `helmsman monitor` shows it, and prints as a
/// JSON line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MonitorSample {
    /// Seconds from the program's first tick (a `run`), from the first
    /// sample seen (otherwise); as in a recording's `t_s`.
    pub t_s: f64,
    /// The device's tick counter.
    pub tick: u64,
    /// What the device is doing.
    pub state: State,
    /// The segment playing in the unrolled program, if one plays.
    pub segment: Option<u16>,
    /// The segment's label in the script, when the holder runs one.
    pub label: Option<String>,
    /// The share of the program played, 0 to 1, when a program runs.
    pub progress: Option<f64>,
    /// The field setpoint per axis after the device's limits and slew, mT.
    pub setpoint_mt: [f32; 3],
    /// The coil current per axis, A (measured where the device senses it).
    pub current_a: [f32; 3],
    /// The latched fault, in words, while the device is faulted.
    pub fault: Option<String>,
    /// Samples this monitor missed because it read too slowly (the holder
    /// drops them rather than wait), counted since it started.
    pub dropped: u64,
}

/// What the second terminals have asked the holder so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Asked {
    /// A controlled stop was asked for (and is being sent).
    pub stop: bool,
    /// An emergency stop was sent.
    pub estop: bool,
}

/// Why the control socket could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// The directory of the sockets is unsafe or cannot be made.
    #[error("control socket directory {path}: {why}")]
    Directory {
        /// The directory.
        path: String,
        /// What is wrong with it.
        why: String,
    },
    /// Something other than this user's socket has the socket's name.
    #[error("{path} is not a control socket of this user ({what}); remove it if nothing uses it")]
    NotOurs {
        /// The socket's path.
        path: String,
        /// What it is instead.
        what: String,
    },
    /// Another process already answers on the socket.
    #[error("another helmsman already answers on the control socket {path}")]
    Taken {
        /// The socket's path.
        path: String,
    },
    /// The socket could not be made, reached, read or written.
    #[error("control socket {path}: {source}")]
    Io {
        /// The socket's path.
        path: String,
        /// What the OS said.
        source: io::Error,
    },
    /// The other end sent something that is not the control protocol.
    #[error("control socket {path}: {what}")]
    Protocol {
        /// The socket's path.
        path: String,
        /// What was wrong.
        what: String,
    },
}

fn shown(path: &Path) -> String {
    crate::text::printable(&path.display().to_string()).into_owned()
}

/// The directory of this user's control sockets: `$XDG_RUNTIME_DIR/helmsman`
/// when that is set to an absolute path, else `helmsman-UID` in the temp
/// directory.
pub fn socket_dir() -> PathBuf {
    match std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from) {
        Some(d) if d.is_absolute() => d.join("helmsman"),
        _ => std::env::temp_dir().join(format!("helmsman-{}", nix::unistd::geteuid())),
    }
}

/// The control socket of `port`: one per port, named by a readable part
/// of the port's name and a hash of it (of the path a symbolic link such
/// as `/dev/serial/by-id/...` resolves to, so that both names of a port
/// meet at one socket).
pub fn socket_path(port: &str) -> PathBuf {
    socket_dir().join(socket_name(port))
}

fn socket_name(port: &str) -> String {
    let canonical = if crate::tcp::address(port).is_some() {
        port.to_owned()
    } else {
        std::fs::canonicalize(port).map_or_else(|_| port.to_owned(), |p| p.display().to_string())
    };
    // FNV-1a: stable across builds and processes, unlike std's hasher.
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for b in canonical.bytes() {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    // A Unix socket's path is limited to about 100 bytes: the readable
    // part is cut, the hash tells ports apart.
    let readable: String = canonical
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let readable = readable.trim_matches('_');
    let readable: String = readable.chars().take(32).collect();
    format!("{readable}-{hash:016x}.sock")
}

/// Makes the socket directory if needed and checks that only this user
/// can enter it.
fn ensure_dir(dir: &Path) -> Result<(), ControlError> {
    let err = |why: String| ControlError::Directory {
        path: shown(dir),
        why,
    };
    match std::fs::DirBuilder::new().mode(0o700).create(dir) {
        Ok(()) => {}
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(err(format!("cannot be created ({e})"))),
    }
    let m = std::fs::symlink_metadata(dir).map_err(|e| err(format!("cannot be examined ({e})")))?;
    if !m.is_dir() {
        return Err(err("is not a directory".into()));
    }
    if m.uid() != nix::unistd::geteuid().as_raw() {
        return Err(err(format!(
            "belongs to user {}, not to this one; set XDG_RUNTIME_DIR to a directory of your own",
            m.uid()
        )));
    }
    if m.mode() & 0o077 != 0 {
        return Err(err(format!(
            "others may enter it (mode {:o}); `chmod 700` it",
            m.mode() & 0o777
        )));
    }
    Ok(())
}

/// Checks that `path` is a socket of this user before it is trusted or
/// removed.
fn check_ours(path: &Path) -> Result<(), ControlError> {
    let m = std::fs::symlink_metadata(path).map_err(|e| ControlError::Io {
        path: shown(path),
        source: e,
    })?;
    let what = if m.file_type().is_socket() {
        if m.uid() == nix::unistd::geteuid().as_raw() {
            return Ok(());
        }
        format!("a socket of user {}", m.uid())
    } else if m.is_dir() {
        "a directory".into()
    } else {
        "not a socket".into()
    };
    Err(ControlError::NotOurs {
        path: shown(path),
        what,
    })
}

/// Reads one line of at most [`MAX_LINE`] bytes; `None` at the end of the
/// stream.
async fn read_line<R: AsyncBufRead + Unpin>(
    reader: &mut R,
    path: &Path,
) -> Result<Option<String>, ControlError> {
    let mut buf = Vec::new();
    let n = (&mut *reader)
        .take(MAX_LINE as u64 + 1)
        .read_until(b'\n', &mut buf)
        .await
        .map_err(|e| ControlError::Io {
            path: shown(path),
            source: e,
        })?;
    if n == 0 {
        return Ok(None);
    }
    let protocol = |what: String| ControlError::Protocol {
        path: shown(path),
        what,
    };
    if buf.last() != Some(&b'\n') {
        return Err(protocol(if buf.len() > MAX_LINE {
            format!("a line longer than {MAX_LINE} bytes")
        } else {
            "a line cut short by the end of the stream".into()
        }));
    }
    buf.pop();
    String::from_utf8(buf)
        .map(Some)
        .map_err(|_| protocol("a line that is not UTF-8".into()))
}

/// Writes `value` as one JSON line.
async fn write_line<T: Serialize>(
    writer: &mut OwnedWriteHalf,
    value: &T,
    path: &Path,
) -> Result<(), ControlError> {
    let mut line = serde_json::to_vec(value).map_err(|e| ControlError::Protocol {
        path: shown(path),
        what: format!("cannot encode a line: {e}"),
    })?;
    line.push(b'\n');
    writer.write_all(&line).await.map_err(|e| ControlError::Io {
        path: shown(path),
        source: e,
    })
}

fn parse<T: for<'de> Deserialize<'de>>(
    line: &str,
    what: &str,
    path: &Path,
) -> Result<T, ControlError> {
    serde_json::from_str(line).map_err(|e| ControlError::Protocol {
        path: shown(path),
        what: format!(
            "not {what} ({e}): {}",
            crate::text::printable(&line.chars().take(80).collect::<String>())
        ),
    })
}

/// A connection from a second terminal to the holder of a port.
pub struct Connection {
    path: PathBuf,
    reader: BufReader<OwnedReadHalf>,
    writer: OwnedWriteHalf,
}

impl Connection {
    /// Connects to the holder of `port`, if one answers: `None` when there
    /// is no socket, or only a stale one that a killed holder left.
    pub async fn open(port: &str) -> Result<Option<Connection>, ControlError> {
        let path = socket_path(port);
        match std::fs::symlink_metadata(&path) {
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
            _ => check_ours(&path)?,
        }
        match UnixStream::connect(&path).await {
            Ok(stream) => {
                let (r, w) = stream.into_split();
                Ok(Some(Connection {
                    path,
                    reader: BufReader::new(r),
                    writer: w,
                }))
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::ConnectionRefused | io::ErrorKind::NotFound
                ) =>
            {
                Ok(None)
            }
            Err(e) => Err(ControlError::Io {
                path: shown(&path),
                source: e,
            }),
        }
    }

    /// The socket's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Sends `request` and reads the holder's answer.
    pub async fn request(&mut self, request: Request) -> Result<Reply, ControlError> {
        write_line(&mut self.writer, &request, &self.path).await?;
        let line = tokio::time::timeout(REPLY_TIMEOUT, read_line(&mut self.reader, &self.path))
            .await
            .map_err(|_| ControlError::Protocol {
                path: shown(&self.path),
                what: format!(
                    "no answer to `{}` within {} s",
                    request.name(),
                    REPLY_TIMEOUT.as_secs()
                ),
            })??;
        match line {
            Some(l) => parse(&l, "an answer", &self.path),
            None => Err(ControlError::Protocol {
                path: shown(&self.path),
                what: format!(
                    "the holder closed the connection without answering `{}` (it was ending)",
                    request.name()
                ),
            }),
        }
    }

    /// The next line of a monitor's feed; `None` when the holder closed the
    /// connection without a [`Feed::End`].
    pub async fn feed(&mut self) -> Result<Option<Feed>, ControlError> {
        match read_line(&mut self.reader, &self.path).await? {
            Some(l) => parse(&l, "a feed line", &self.path).map(Some),
            None => Ok(None),
        }
    }
}

/// What the request handlers share.
struct Shared {
    client: Arc<Client>,
    holder: String,
    path: PathBuf,
    asked: watch::Sender<Asked>,
    feed: broadcast::Sender<Feed>,
    fault: Mutex<Option<String>>,
}

/// The listening side, in the process that holds the port. Dropping it
/// stops listening and removes the socket; [`Server::close`] first tells
/// the monitors why and lets the requests in progress finish.
pub struct Server {
    shared: Arc<Shared>,
    identity: (u64, u64),
    accept: JoinHandle<()>,
    faults: JoinHandle<()>,
    alive: Option<mpsc::Sender<()>>,
    done: mpsc::Receiver<()>,
}

impl Server {
    /// Listens on the control socket of `port` for requests to `client`.
    /// A socket that no process answers on (a killed holder's) is
    /// replaced; one that answers is [`ControlError::Taken`].
    pub fn bind(port: &str, client: Arc<Client>, holder: String) -> Result<Server, ControlError> {
        let path = socket_path(port);
        if let Some(dir) = path.parent() {
            ensure_dir(dir)?;
        }
        let io_err = |e| ControlError::Io {
            path: shown(&path),
            source: e,
        };
        let listener = match UnixListener::bind(&path) {
            Ok(l) => l,
            Err(e) if e.kind() == io::ErrorKind::AddrInUse => {
                check_ours(&path)?;
                if std::os::unix::net::UnixStream::connect(&path).is_ok() {
                    return Err(ControlError::Taken { path: shown(&path) });
                }
                std::fs::remove_file(&path).map_err(io_err)?;
                UnixListener::bind(&path).map_err(io_err)?
            }
            Err(e) => return Err(io_err(e)),
        };
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).map_err(io_err)?;
        let m = std::fs::symlink_metadata(&path).map_err(io_err)?;
        let (asked, _) = watch::channel(Asked::default());
        let (feed, _) = broadcast::channel(FEED_BACKLOG);
        let shared = Arc::new(Shared {
            client,
            holder,
            path,
            asked,
            feed,
            fault: Mutex::new(None),
        });
        let (alive, done) = mpsc::channel(1);
        let accept = tokio::spawn(accept_loop(listener, shared.clone(), alive.clone()));
        let faults = tokio::spawn(track_faults(shared.clone()));
        Ok(Server {
            shared,
            identity: (m.dev(), m.ino()),
            accept,
            faults,
            alive: Some(alive),
            done,
        })
    }

    /// The socket's path.
    pub fn path(&self) -> &Path {
        &self.shared.path
    }

    /// What has been asked so far.
    pub fn asked(&self) -> Asked {
        *self.shared.asked.borrow()
    }

    /// Resolves once a second terminal has asked for a controlled stop.
    pub async fn stop_asked(&self) {
        self.until(|a| a.stop).await;
    }

    /// Resolves once a second terminal has sent an emergency stop.
    pub async fn estop_asked(&self) {
        self.until(|a| a.estop).await;
    }

    async fn until(&self, what: impl Fn(&Asked) -> bool) {
        let mut rx = self.shared.asked.subscribe();
        if rx.wait_for(what).await.is_err() {
            std::future::pending::<()>().await;
        }
    }

    /// Hands a sample to every monitor, at once: a monitor that is behind
    /// loses its oldest samples instead of holding this up. The latched
    /// fault is filled in while the device is faulted.
    pub fn publish(&self, mut sample: MonitorSample) {
        if sample.state == State::Faulted && sample.fault.is_none() {
            sample.fault = self.shared.fault.lock().ok().and_then(|f| f.clone());
        }
        // No monitor listening is not an error.
        let _ = self.shared.feed.send(Feed::Sample(sample));
    }

    /// Tells the monitors `why` the holder ends, lets the requests in
    /// progress finish (for a few seconds at most), and removes the socket.
    pub async fn close(mut self, why: &str) {
        self.accept.abort();
        let _ = self.shared.feed.send(Feed::End {
            why: why.to_owned(),
        });
        self.alive = None;
        // The accept loop's token goes with the task; each handler's with
        // the handler.
        let _ = tokio::time::timeout(Duration::from_secs(3), self.done.recv()).await;
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.accept.abort();
        self.faults.abort();
        // Only the socket this server made: a later holder may have
        // replaced a socket it took for stale.
        let path = &self.shared.path;
        if let Ok(m) = std::fs::symlink_metadata(path) {
            if (m.dev(), m.ino()) == self.identity {
                let _ = std::fs::remove_file(path);
            }
        }
    }
}

/// Remembers the latched fault in words, for the monitors' samples.
async fn track_faults(shared: Arc<Shared>) {
    let mut events = shared.client.events();
    loop {
        match events.recv().await {
            Ok(Event::Fault { record, .. }) => {
                if let Ok(mut last) = shared.fault.lock() {
                    *last = Some(crate::explain::fault(&record.fault));
                }
            }
            Ok(Event::Closed(_)) | Err(broadcast::error::RecvError::Closed) => return,
            Ok(Event::Telemetry { .. }) | Err(broadcast::error::RecvError::Lagged(_)) => {}
        }
    }
}

async fn accept_loop(listener: UnixListener, shared: Arc<Shared>, alive: mpsc::Sender<()>) {
    let me = nix::unistd::geteuid().as_raw();
    loop {
        let Ok((stream, _)) = listener.accept().await else {
            // Out of descriptors, say: try again shortly rather than spin.
            tokio::time::sleep(Duration::from_millis(50)).await;
            continue;
        };
        // The socket's mode already keeps others out; this also holds
        // while it is being set.
        if !stream.peer_cred().is_ok_and(|c| c.uid() == me) {
            continue;
        }
        tokio::spawn(serve(stream, shared.clone(), alive.clone()));
    }
}

/// Answers one connection.
async fn serve(stream: UnixStream, shared: Arc<Shared>, _alive: mpsc::Sender<()>) {
    let path = shared.path.clone();
    let (r, mut w) = stream.into_split();
    let mut reader = BufReader::new(r);
    let line = match tokio::time::timeout(REQUEST_TIMEOUT, read_line(&mut reader, &path)).await {
        Ok(Ok(Some(line))) => line,
        Ok(Ok(None)) => return,
        Ok(Err(e)) => {
            let _ = write_line(&mut w, &failed(&shared, e.to_string(), false), &path).await;
            return;
        }
        Err(_) => return,
    };
    let request: Request = match parse(&line, "a request", &path) {
        Ok(r) => r,
        Err(e) => {
            let _ = write_line(&mut w, &failed(&shared, e.to_string(), false), &path).await;
            return;
        }
    };
    if request == Request::Monitor {
        monitor(&shared, w).await;
        return;
    }
    let reply = match forward(&shared, request).await {
        Ok(status) => Reply::Done {
            holder: shared.holder.clone(),
            status: Box::new(status),
        },
        Err(e) => failed(&shared, e.to_string(), e.is_link()),
    };
    let _ = write_line(&mut w, &reply, &path).await;
}

fn failed(shared: &Shared, error: String, link: bool) -> Reply {
    Reply::Failed {
        holder: shared.holder.clone(),
        error,
        link,
    }
}

/// Sends `request` over the holder's link; the device's status after it.
async fn forward(shared: &Shared, request: Request) -> Result<Status, crate::client::Error> {
    let client = &shared.client;
    match request {
        Request::Estop => {
            // At once: ahead of whatever the holder has queued.
            client.emergency_stop().await?;
            shared.asked.send_modify(|a| a.estop = true);
            client.status().await
        }
        Request::Stop => {
            // The holder hears of it first, so that it takes the idle
            // device that follows for a stop, not for the program's end.
            shared.asked.send_modify(|a| a.stop = true);
            client.stop().await?;
            let deadline = tokio::time::Instant::now() + SETTLE_TIMEOUT;
            loop {
                let s = client.status().await?;
                if matches!(s.state, State::Idle | State::Faulted)
                    || tokio::time::Instant::now() > deadline
                {
                    return Ok(s);
                }
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        }
        Request::Status | Request::Monitor => client.status().await,
    }
}

/// Streams the feed to one monitor until the holder ends or the monitor
/// goes away.
async fn monitor(shared: &Shared, mut w: OwnedWriteHalf) {
    let path = &shared.path;
    let mut feed = shared.feed.subscribe();
    let hello = Reply::Monitoring {
        holder: shared.holder.clone(),
    };
    if write_line(&mut w, &hello, path).await.is_err() {
        return;
    }
    let mut dropped = 0u64;
    loop {
        match feed.recv().await {
            Ok(Feed::Sample(mut s)) => {
                s.dropped = dropped;
                if write_line(&mut w, &Feed::Sample(s), path).await.is_err() {
                    return;
                }
            }
            Ok(end @ Feed::End { .. }) => {
                let _ = write_line(&mut w, &end, path).await;
                return;
            }
            Err(broadcast::error::RecvError::Lagged(n)) => dropped += n,
            Err(broadcast::error::RecvError::Closed) => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_port_has_its_own_short_socket_name() {
        let a = socket_name("/dev/helmsman-test-port-a");
        let b = socket_name("/dev/helmsman-test-port-b");
        assert_ne!(a, b);
        assert!(a.starts_with("dev_helmsman-test-port-a-"), "{a}");
        assert!(a.ends_with(".sock"));
        assert_eq!(a, socket_name("/dev/helmsman-test-port-a"), "stable");
        let long = socket_name(&format!("tcp://{}:7000", "h".repeat(500)));
        assert!(long.len() <= 32 + 1 + 16 + 5, "{long}");
        let odd = socket_name("tcp://[::1]:7000/\u{1b}x");
        assert!(
            odd.chars()
                .all(|c| c.is_ascii_alphanumeric() || "._-".contains(c)),
            "{odd}"
        );
    }

    #[test]
    fn requests_and_replies_read_back() {
        for r in [
            Request::Stop,
            Request::Estop,
            Request::Status,
            Request::Monitor,
        ] {
            let line = serde_json::to_string(&r).unwrap();
            assert_eq!(line, format!("{{\"request\":\"{}\"}}", r.name()));
            assert_eq!(serde_json::from_str::<Request>(&line).unwrap(), r);
        }
        assert!(serde_json::from_str::<Request>("{\"request\":\"launch\"}").is_err());
    }
}
