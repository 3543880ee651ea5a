//! The async client: one connection to a device over any byte stream.
//!
//! Requests carry a sequence number and the device's reply carries it back;
//! a reader task routes each reply to the request waiting for it, and
//! telemetry and fault events to [`Client::events`]. A request with no reply
//! within [`Options::timeout`] is sent again, with the same sequence number,
//! up to [`Options::retries`] times. A heartbeat task keeps the device's link
//! watchdog fed and declares the link dead when nothing at all arrives for
//! [`Options::silence`].
//!
//! ```no_run
//! # async fn demo() -> Result<(), helmsman_host::client::Error> {
//! use helmsman_host::client::{Client, Options};
//! let (near, _far) = tokio::io::duplex(4096);
//! let client = Client::connect(near, Options::default()).await?;
//! println!("{}", client.info().firmware);
//! client.set_fields([0.0, 10.0, 0.0]).await?;
//! # Ok(()) }
//! ```

mod error;

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU16, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use helmsman_protocol::frame::{self, Decoder, FrameError};
use helmsman_protocol::{
    Axis, DeviceMessage, FaultRecord, HostMessage, Info, NackReason, Segment, Start, Status,
    Telemetry, Waveform, MAX_FRAME_LEN, PROTOCOL_VERSION,
};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::sync::{broadcast, oneshot, watch};
use tokio::task::JoinHandle;

pub use error::{Error, LinkError};

/// Timing of the client.
#[derive(Debug, Clone)]
pub struct Options {
    /// How long to wait for a reply before sending the request again.
    pub timeout: Duration,
    /// How many times a request is sent again before the link is declared failed.
    pub retries: u32,
    /// Heartbeat period; `None` picks a third of the device's watchdog timeout.
    pub heartbeat: Option<Duration>,
    /// The link is dead when nothing arrives for this long.
    pub silence: Duration,
    /// Whether this client keeps the device's fields on while it lives: it
    /// sends a `Heartbeat` whenever no command or heartbeat went out for a
    /// heartbeat period, however many status requests it sends. A client
    /// that only watches the device (`false`) pings instead, which tells it
    /// the link is alive but feeds no watchdog (`docs/protocol.md` §4): a
    /// field whose host has gone is not kept on by a monitor.
    pub keeps_fields: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            timeout: Duration::from_millis(300),
            retries: 3,
            heartbeat: None,
            silence: Duration::from_millis(1500),
            keeps_fields: true,
        }
    }
}

/// Something the device sent unasked.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A telemetry sample, with the device's event counter.
    Telemetry {
        /// The device's event counter (gaps mean lost samples).
        counter: u16,
        /// The sample.
        sample: Telemetry,
    },
    /// A fault was latched.
    Fault {
        /// The device's event counter: telemetry and faults count
        /// together, so a gap count over the samples alone would take this
        /// number for a lost sample.
        counter: u16,
        /// What was latched.
        record: FaultRecord,
    },
    /// The link is gone; no more events follow.
    Closed(LinkError),
}

/// What the reader hands to a waiting request.
enum Reply {
    Message(DeviceMessage),
    /// A frame of another protocol version, with its payload when that is
    /// one byte (a message without fields: its kind).
    OtherVersion {
        version: u8,
        lone_byte: Option<u8>,
    },
}

/// Who executed an emergency stop sent without a session
/// ([`Client::emergency_stop_first`]).
pub enum Stopped {
    /// A device of this protocol version, with the session opened after
    /// the stop.
    ThisVersion(Client),
    /// A device of another protocol version, which answered `Ack` in its
    /// own (its `Ack` is the same lone byte in every version); no session.
    OtherVersion(u8),
}

struct Shared {
    writer: tokio::sync::Mutex<Box<dyn AsyncWrite + Send + Unpin>>,
    pending: Mutex<HashMap<u16, oneshot::Sender<Reply>>>,
    next_seq: AtomicU16,
    closed: watch::Sender<Option<LinkError>>,
    events: broadcast::Sender<Event>,
    last_rx: Mutex<Instant>,
    last_tx: Mutex<Instant>,
    /// When a frame that feeds the device's link watchdog last went out.
    last_fed: Mutex<Instant>,
    /// A heartbeat waits for its turn or is in flight.
    heartbeat_queued: AtomicBool,
    /// One request at a time: the device answers a retransmission from its
    /// record of the last frame it executed, which only works when that
    /// frame is the one being retransmitted.
    inflight: tokio::sync::Mutex<()>,
    options: Options,
}

impl Shared {
    fn close(&self, why: LinkError) {
        let first = self.closed.send_if_modified(|c| {
            if c.is_none() {
                *c = Some(why.clone());
                true
            } else {
                false
            }
        });
        if first {
            // Dropping the senders wakes every waiting request.
            self.pending.lock().expect("pending lock").clear();
            let _ = self.events.send(Event::Closed(why));
        }
    }

    fn closed_reason(&self) -> Option<LinkError> {
        self.closed.borrow().clone()
    }
}

/// A connection to one device. Dropping it stops its tasks.
pub struct Client {
    shared: Arc<Shared>,
    info: Info,
    tasks: Vec<JoinHandle<()>>,
}

impl Drop for Client {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

fn request_name(m: &HostMessage) -> &'static str {
    match m {
        HostMessage::Hello { .. } => "Hello",
        HostMessage::Ping => "Ping",
        HostMessage::SetWaveforms { .. } => "SetWaveforms",
        HostMessage::ProgramBegin { .. } => "ProgramBegin",
        HostMessage::ProgramSegment { .. } => "ProgramSegment",
        HostMessage::ProgramCommit { .. } => "ProgramCommit",
        HostMessage::Run { .. } => "Run",
        HostMessage::Stop => "Stop",
        HostMessage::EmergencyStop => "EmergencyStop",
        HostMessage::ClearFault => "ClearFault",
        HostMessage::GetStatus => "GetStatus",
        HostMessage::Subscribe { .. } => "Subscribe",
        HostMessage::Heartbeat => "Heartbeat",
    }
}

/// Whether an I/O error means the other end is gone. On a pty `EIO` is what
/// the slave reads once the master closes; `BrokenPipe` is what serialport
/// reports on a hang-up.
pub fn is_disconnect(e: &std::io::Error) -> bool {
    use std::io::ErrorKind as K;
    matches!(
        e.kind(),
        K::BrokenPipe
            | K::UnexpectedEof
            | K::ConnectionReset
            | K::ConnectionAborted
            | K::NotConnected
    ) || e.raw_os_error() == Some(5)
}

impl Client {
    /// Opens a session on `stream`: starts the reader, sends `Hello`, checks
    /// the protocol version, and starts the heartbeat.
    pub async fn connect<S>(stream: S, options: Options) -> Result<Client, Error>
    where
        S: AsyncRead + AsyncWrite + Send + 'static,
    {
        Client::start(stream, options).await?.open_session().await
    }

    /// Sends `EmergencyStop` on `stream` before anything else, without the
    /// `Hello` of a session: its frame is the same in every protocol
    /// version, and a device executes it from a host of any version
    /// (`docs/protocol.md` §2), so no round trip comes before the stop and
    /// a device of another version stops too. Retransmitted like any
    /// request. Once a device of this version has stopped, a session is
    /// opened on the same stream for what follows (its status); with a
    /// device of another version there is none.
    pub async fn emergency_stop_first<S>(stream: S, options: Options) -> Result<Stopped, Error>
    where
        S: AsyncRead + AsyncWrite + Send + 'static,
    {
        let client = Client::start(stream, options).await?;
        let shared = &client.shared;
        let reply =
            send_for_reply(shared, HostMessage::EmergencyStop, shared.options.retries).await?;
        match reply {
            Reply::Message(m) => {
                acked("EmergencyStop", m)?;
                Ok(Stopped::ThisVersion(client.open_session().await?))
            }
            Reply::OtherVersion {
                version,
                lone_byte: Some(DeviceMessage::ACK_KIND),
            } => Ok(Stopped::OtherVersion(version)),
            // A device of another version that refused it: one from
            // before emergency stops were taken from any version.
            Reply::OtherVersion { version, .. } => Err(Error::VersionMismatch {
                device: version,
                host: PROTOCOL_VERSION,
            }),
        }
    }

    /// The reader started on `stream` and the line flushed, before `Hello`.
    async fn start<S>(stream: S, options: Options) -> Result<Client, Error>
    where
        S: AsyncRead + AsyncWrite + Send + 'static,
    {
        let (reader, writer) = tokio::io::split(stream);
        let (closed, _) = watch::channel(None);
        let (events, _) = broadcast::channel(4096);
        let shared = Arc::new(Shared {
            writer: tokio::sync::Mutex::new(Box::new(writer)),
            pending: Mutex::new(HashMap::new()),
            next_seq: AtomicU16::new(1),
            closed,
            events,
            last_rx: Mutex::new(Instant::now()),
            last_tx: Mutex::new(Instant::now()),
            last_fed: Mutex::new(Instant::now()),
            heartbeat_queued: AtomicBool::new(false),
            inflight: tokio::sync::Mutex::new(()),
            options,
        });
        let reader_task = tokio::spawn(read_loop(shared.clone(), reader));
        let client = Client {
            shared,
            // Replaced by the device's answer in `open_session`.
            info: placeholder_info(),
            tasks: vec![reader_task],
        };
        // A leading delimiter flushes whatever line noise the device holds.
        client.write_raw(&[0]).await?;
        Ok(client)
    }

    /// Says `Hello`, checks the device's version and `Info`, and starts the
    /// heartbeat.
    async fn open_session(mut self) -> Result<Client, Error> {
        let reply = self
            .request(HostMessage::Hello {
                version: PROTOCOL_VERSION,
            })
            .await?;
        self.info = match reply {
            DeviceMessage::Info(info) => info,
            DeviceMessage::Nack(NackReason::VersionMismatch { device }) => {
                return Err(Error::VersionMismatch {
                    device,
                    host: PROTOCOL_VERSION,
                })
            }
            DeviceMessage::Nack(r) => return Err(Error::Refused(r)),
            other => {
                return Err(Error::Unexpected {
                    request: "Hello",
                    reply: Box::new(other),
                })
            }
        };
        if self.info.protocol_version != PROTOCOL_VERSION {
            return Err(Error::VersionMismatch {
                device: self.info.protocol_version,
                host: PROTOCOL_VERSION,
            });
        }
        validate_info(&self.info)?;
        let period = self.shared.options.heartbeat.unwrap_or_else(|| {
            Duration::from_millis((self.info.watchdog_ms / 3).clamp(20, 500) as u64)
        });
        self.tasks
            .push(tokio::spawn(heartbeat_loop(self.shared.clone(), period)));
        Ok(self)
    }

    /// The device's description of itself, from `Hello`.
    pub fn info(&self) -> &Info {
        &self.info
    }

    /// A receiver of telemetry, faults and the link's end, from now on.
    /// [`Event::Closed`] is sent once, when the link goes: a receiver taken
    /// after that sees nothing, so check [`Client::link_error`] too.
    pub fn events(&self) -> broadcast::Receiver<Event> {
        self.shared.events.subscribe()
    }

    /// Why the link is gone, if it is.
    pub fn link_error(&self) -> Option<LinkError> {
        self.shared.closed_reason()
    }

    /// Resolves when the link is gone, with the reason.
    pub async fn closed(&self) -> LinkError {
        let mut rx = self.shared.closed.subscribe();
        loop {
            if let Some(why) = rx.borrow_and_update().clone() {
                return why;
            }
            if rx.changed().await.is_err() {
                return LinkError::Disconnected("client dropped".into());
            }
        }
    }

    async fn write_raw(&self, bytes: &[u8]) -> Result<(), LinkError> {
        write_bytes(&self.shared, bytes).await
    }

    /// Sends `message` and waits for the reply with its sequence number,
    /// sending it again after each [`Options::timeout`].
    pub async fn request(&self, message: HostMessage) -> Result<DeviceMessage, Error> {
        request_on(&self.shared, message, self.shared.options.retries).await
    }

    /// Sends `message` and expects an `Ack`.
    pub async fn command(&self, message: HostMessage) -> Result<(), Error> {
        let name = request_name(&message);
        acked(name, self.request(message).await?)
    }

    /// Checks `axes` against the device's limits before sending, as the
    /// device will.
    pub fn check_axes(&self, axes: &[Waveform; 3]) -> Result<(), Error> {
        for axis in helmsman_protocol::Axis::ALL {
            let i = axis.index();
            let limit = self.info.limits_mt[i].min(helmsman_protocol::limits::FIELD_LIMIT_MT[i]);
            axes[i]
                .check_against(axis, limit)
                .map_err(|r| Error::Rejected(crate::explain::signed(r, &axes[i])))?;
            if let Some(slope) = axes[i].max_slope_mt_per_s() {
                let max = self.info.slew_mt_per_s[i];
                if max > 0.0 && slope > max {
                    return Err(Error::Rejected(NackReason::SlewExceeded {
                        axis,
                        requested_mt_per_s: slope,
                        limit_mt_per_s: max,
                    }));
                }
            }
        }
        Ok(())
    }

    /// Replaces the output with `axes` (checked here first).
    pub async fn set_waveforms(&self, axes: [Waveform; 3]) -> Result<(), Error> {
        self.check_axes(&axes)?;
        self.command(HostMessage::SetWaveforms { axes }).await
    }

    /// Holds constant fields, in mT (x, y, z).
    pub async fn set_fields(&self, mt: [f32; 3]) -> Result<(), Error> {
        self.set_waveforms(mt.map(Waveform::constant)).await
    }

    /// Uploads and commits program `id` (each segment checked here first).
    pub async fn upload(&self, id: u32, segments: &[Segment]) -> Result<(), Error> {
        for s in segments {
            s.check().map_err(Error::Rejected)?;
            self.check_axes(&s.axes)?;
        }
        if segments.len() > self.info.program_capacity as usize {
            return Err(Error::Rejected(NackReason::ProgramTooLarge {
                capacity: self.info.program_capacity,
            }));
        }
        let count = u16::try_from(segments.len()).map_err(|_| {
            Error::Rejected(NackReason::ProgramTooLarge {
                capacity: self.info.program_capacity,
            })
        })?;
        self.command(HostMessage::ProgramBegin {
            id,
            segments: count,
            checksum: helmsman_protocol::segment::program_checksum(segments),
        })
        .await?;
        for (index, segment) in segments.iter().enumerate() {
            self.command(HostMessage::ProgramSegment {
                index: index as u16,
                segment: *segment,
            })
            .await?;
        }
        self.command(HostMessage::ProgramCommit { id }).await
    }

    /// Runs committed program `id`.
    pub async fn run(&self, id: u32, start: Start) -> Result<(), Error> {
        self.command(HostMessage::Run { id, start }).await
    }

    /// Controlled stop: the device ramps every axis to zero.
    pub async fn stop(&self) -> Result<(), Error> {
        self.command(HostMessage::Stop).await
    }

    /// Emergency stop: zero output now, fault latched.
    ///
    /// Sent at once, beside a request still waiting for its reply: the
    /// protocol lets a host send `EmergencyStop` at any time (the device
    /// always executes it and never answers a retransmission from it), so
    /// it does not queue behind an upload or a status poll.
    pub async fn emergency_stop(&self) -> Result<(), Error> {
        let reply = send_request(
            &self.shared,
            HostMessage::EmergencyStop,
            self.shared.options.retries,
        )
        .await?;
        acked("EmergencyStop", reply)
    }

    /// Clears a latched fault.
    pub async fn clear_fault(&self) -> Result<(), Error> {
        self.command(HostMessage::ClearFault).await
    }

    /// Telemetry at `rate_hz` (0 stops it).
    pub async fn subscribe(&self, rate_hz: u16) -> Result<(), Error> {
        self.command(HostMessage::Subscribe { rate_hz }).await
    }

    /// The device's status.
    pub async fn status(&self) -> Result<Status, Error> {
        match self.request(HostMessage::GetStatus).await? {
            DeviceMessage::Status(s) => Ok(s),
            DeviceMessage::Nack(r) => Err(Error::Refused(r)),
            other => Err(Error::Unexpected {
                request: "GetStatus",
                reply: Box::new(other),
            }),
        }
    }

    /// Round trip time of one `Ping`.
    pub async fn ping(&self) -> Result<Duration, Error> {
        let t0 = Instant::now();
        self.command(HostMessage::Ping).await?;
        Ok(t0.elapsed())
    }
}

/// Checks the values of a device's `Info` that the host computes with:
/// the coil constants, which turn currents into fields. A device must not
/// make the host divide by zero or plot NaN, so a bad one is an error that
/// names the field and axis.
pub fn validate_info(info: &Info) -> Result<(), Error> {
    for (axis, &k) in Axis::ALL.iter().zip(&info.field_per_current_mt_per_a) {
        if !(k.is_finite() && k > 0.0) {
            return Err(Error::InvalidInfo {
                field: format!("field_per_current_mt_per_a[{}]", axis.name()),
                value: k,
                expected: "it must be finite and positive (mT per A)",
            });
        }
    }
    Ok(())
}

/// What `Client::info` holds until the device has answered `Hello`; never
/// seen by a caller, since `connect` returns only after the answer.
fn placeholder_info() -> Info {
    Info {
        firmware: heapless::String::new(),
        firmware_version: heapless::String::new(),
        protocol_version: PROTOCOL_VERSION,
        limits_mt: helmsman_protocol::limits::FIELD_LIMIT_MT,
        slew_mt_per_s: [0.0; 3],
        field_per_current_mt_per_a: [1.0; 3],
        magnitude_limit_mt: None,
        tick_hz: 0,
        program_capacity: 0,
        watchdog_ms: 0,
        capabilities: 0,
    }
}

async fn write_bytes(shared: &Shared, bytes: &[u8]) -> Result<(), LinkError> {
    if let Some(why) = shared.closed_reason() {
        return Err(why);
    }
    let mut w = shared.writer.lock().await;
    let result = async {
        w.write_all(bytes).await?;
        w.flush().await
    }
    .await;
    match result {
        Ok(()) => {
            *shared.last_tx.lock().expect("tx lock") = Instant::now();
            Ok(())
        }
        Err(e) => {
            let why = if is_disconnect(&e) {
                LinkError::Disconnected(e.to_string())
            } else {
                LinkError::Io(e.to_string())
            };
            shared.close(why.clone());
            Err(why)
        }
    }
}

async fn request_on(
    shared: &Shared,
    message: HostMessage,
    retries: u32,
) -> Result<DeviceMessage, Error> {
    let _turn = shared.inflight.lock().await;
    send_request(shared, message, retries).await
}

/// `Ok` for an `Ack` to `request`; a `Nack` is a refusal, anything else
/// unexpected.
fn acked(request: &'static str, reply: DeviceMessage) -> Result<(), Error> {
    match reply {
        DeviceMessage::Ack => Ok(()),
        DeviceMessage::Nack(r) => Err(Error::Refused(r)),
        other => Err(Error::Unexpected {
            request,
            reply: Box::new(other),
        }),
    }
}

/// Sends `message` and waits for its reply, retransmitting; the caller
/// decides whether it waits for its turn first. A reply of another protocol
/// version is an error.
async fn send_request(
    shared: &Shared,
    message: HostMessage,
    retries: u32,
) -> Result<DeviceMessage, Error> {
    match send_for_reply(shared, message, retries).await? {
        Reply::Message(m) => Ok(m),
        Reply::OtherVersion { version, .. } => Err(Error::VersionMismatch {
            device: version,
            host: PROTOCOL_VERSION,
        }),
    }
}

/// [`send_request`], with a reply of another version handed back as it came.
async fn send_for_reply(
    shared: &Shared,
    message: HostMessage,
    retries: u32,
) -> Result<Reply, Error> {
    let name = request_name(&message);
    let seq = shared.next_seq.fetch_add(1, Ordering::Relaxed);
    let mut wire = [0u8; MAX_FRAME_LEN];
    let n =
        frame::encode(seq, &message, &mut wire).map_err(|e| LinkError::Encode(format!("{e:?}")))?;
    let (tx, mut rx) = oneshot::channel();
    shared.pending.lock().expect("pending lock").insert(seq, tx);
    let started = Instant::now();
    let timeout = shared.options.timeout;
    for _attempt in 0..=retries {
        if let Err(e) = write_bytes(shared, &wire[..n]).await {
            shared.pending.lock().expect("pending lock").remove(&seq);
            return Err(e.into());
        }
        if message.feeds_watchdog() {
            *shared.last_fed.lock().expect("fed lock") = Instant::now();
        }
        match tokio::time::timeout(timeout, &mut rx).await {
            Ok(Ok(reply)) => return Ok(reply),
            // The sender was dropped: the link closed.
            Ok(Err(_)) => {
                return Err(shared
                    .closed_reason()
                    .unwrap_or_else(|| LinkError::Disconnected("reader stopped".into()))
                    .into())
            }
            Err(_) => continue,
        }
    }
    shared.pending.lock().expect("pending lock").remove(&seq);
    Err(LinkError::Timeout {
        request: name,
        attempts: retries + 1,
        waited: started.elapsed(),
    }
    .into())
}

async fn read_loop<R: AsyncRead + Unpin>(shared: Arc<Shared>, mut reader: R) {
    let mut decoder = Decoder::new();
    let mut buf = [0u8; 1024];
    loop {
        let n = match reader.read(&mut buf).await {
            Ok(0) => {
                shared.close(LinkError::Disconnected("end of stream".into()));
                return;
            }
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => {
                shared.close(if is_disconnect(&e) {
                    LinkError::Disconnected(e.to_string())
                } else {
                    LinkError::Io(e.to_string())
                });
                return;
            }
        };
        *shared.last_rx.lock().expect("rx lock") = Instant::now();
        for &b in &buf[..n] {
            match decoder.push::<DeviceMessage>(b) {
                None => {}
                Some(Ok(f)) => route(&shared, f.seq, f.message),
                Some(Err(FrameError::VersionMismatch {
                    version,
                    seq,
                    lone_byte,
                })) => {
                    if let Some(tx) = shared.pending.lock().expect("pending lock").remove(&seq) {
                        let _ = tx.send(Reply::OtherVersion { version, lone_byte });
                    }
                }
                // Damaged frames are dropped; the request is retransmitted.
                Some(Err(_)) => {}
            }
        }
    }
}

fn route(shared: &Shared, seq: u16, message: DeviceMessage) {
    match message {
        DeviceMessage::Telemetry(sample) => {
            let _ = shared.events.send(Event::Telemetry {
                counter: seq,
                sample,
            });
        }
        DeviceMessage::Fault(record) => {
            let _ = shared.events.send(Event::Fault {
                counter: seq,
                record,
            });
        }
        reply => {
            // A reply to a request that already gave up (or a duplicate
            // answer to a retransmission) has nobody waiting: dropped.
            if let Some(tx) = shared.pending.lock().expect("pending lock").remove(&seq) {
                let _ = tx.send(Reply::Message(reply));
            }
        }
    }
}

async fn heartbeat_loop(shared: Arc<Shared>, period: Duration) {
    let mut tick = tokio::time::interval(period);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tick.tick().await;
        if shared.closed_reason().is_some() {
            return;
        }
        let quiet = shared.last_rx.lock().expect("rx lock").elapsed();
        if quiet > shared.options.silence {
            shared.close(LinkError::Silent(quiet));
            return;
        }
        // Fire and forget: the answer only refreshes `last_rx`, and a lost
        // one is what the silence check above is for.
        if shared.options.keeps_fields {
            // Status requests feed no watchdog: a heartbeat goes out a period
            // after the last command or heartbeat, in its turn after any
            // request in flight, one at a time.
            let unfed = shared.last_fed.lock().expect("fed lock").elapsed();
            if unfed >= period && !shared.heartbeat_queued.swap(true, Ordering::AcqRel) {
                let shared = shared.clone();
                tokio::spawn(async move {
                    let _ = request_on(&shared, HostMessage::Heartbeat, 0).await;
                    shared.heartbeat_queued.store(false, Ordering::Release);
                });
            }
        } else {
            // A watcher only needs to hear the device: a ping when nothing
            // else went out, and none while a request is in flight.
            let idle = shared.last_tx.lock().expect("tx lock").elapsed();
            if idle >= period {
                if let Ok(turn) = shared.inflight.try_lock() {
                    drop(turn);
                    let shared = shared.clone();
                    tokio::spawn(async move {
                        let _ = request_on(&shared, HostMessage::Ping, 0).await;
                    });
                }
            }
        }
    }
}
