//! A small synchronous protocol client over a serial port.
//!
//! It frames [`HostMessage`]s with [`helmsman_protocol::frame`], matches
//! replies to requests by sequence number and keeps events (telemetry and
//! faults) that arrive in between for [`Client::next_event`]. It is
//! deliberately simple and blocking: the suite wants to see exactly what a
//! device does with each request, with nothing hidden by retries.

use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use helmsman_protocol::frame::{self, Decoder};
use helmsman_protocol::segment::program_checksum;
use helmsman_protocol::{
    DeviceMessage, Frame, FrameError, HostMessage, Info, NackReason, Segment, Status,
    MAX_FRAME_LEN, PROTOCOL_VERSION,
};
use serialport::TTYPort;

/// How long a request waits for its reply unless told otherwise.
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(2);

/// How long [`Client::connect`] keeps saying hello. QEMU drops what a guest
/// sends before the host side of its pty is open, and after a reopen bytes
/// flow again only after about a second, so the first hellos can go
/// unanswered.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);

/// A connection to a device over a serial port.
pub struct Client {
    path: String,
    // `None` only between closing and reopening in `reconnect`: a pty cannot
    // be opened twice at once.
    port: Option<TTYPort>,
    decoder: Decoder,
    pending: VecDeque<u8>,
    seq: u16,
    last_sent: Vec<u8>,
    /// Events received while waiting for replies, with the event counter
    /// from their header.
    events: VecDeque<(u16, DeviceMessage)>,
    damaged: usize,
    stale: usize,
}

/// A frame from the device, or the reason it was refused.
type Received = Result<Frame<DeviceMessage>, FrameError>;

impl Client {
    /// Opens the serial port at `path` (115200 8N1; a pty ignores the rate).
    pub fn open(path: &str) -> Result<Self> {
        Ok(Client {
            path: path.to_string(),
            port: Some(open_port(path)?),
            decoder: Decoder::new(),
            pending: VecDeque::new(),
            seq: 0,
            last_sent: Vec::new(),
            events: VecDeque::new(),
            damaged: 0,
            stale: 0,
        })
    }

    /// Opens `path` and says hello until the device answers, within
    /// [`CONNECT_TIMEOUT`]. Returns the client and the device's [`Info`].
    pub fn connect(path: &str) -> Result<(Self, Info)> {
        let mut client = Client::open(path)?;
        let info = client.handshake()?;
        Ok((client, info))
    }

    /// Closes the port, opens it again and says hello, as a host that went
    /// away and came back. Events not yet read are dropped.
    pub fn reconnect(&mut self) -> Result<Info> {
        self.port = None;
        self.port = Some(open_port(&self.path)?);
        self.decoder.reset();
        self.pending.clear();
        self.events.clear();
        self.handshake()
    }

    /// Says hello until the device answers, within [`CONNECT_TIMEOUT`].
    fn handshake(&mut self) -> Result<Info> {
        let deadline = Instant::now() + CONNECT_TIMEOUT;
        loop {
            // A leading delimiter flushes whatever partial frame the device
            // may hold from before.
            self.send_raw(&[0])?;
            let hello = HostMessage::Hello {
                version: PROTOCOL_VERSION,
            };
            match self.request_within(&hello, Duration::from_millis(500)) {
                Ok(DeviceMessage::Info(info)) => {
                    // Replies to earlier, unanswered hellos may still be on
                    // their way: they are dropped by seq, so are not errors.
                    // Nor is the tail of a frame the device was sending
                    // when the port was opened.
                    self.stale = 0;
                    self.damaged = 0;
                    return Ok(info);
                }
                Ok(other) => bail!("device answered Hello with {other:?}"),
                Err(_) if Instant::now() < deadline => {}
                Err(e) => return Err(e.context(format!("no answer to Hello on {}", self.path))),
            }
        }
    }

    /// Sends `message` with sequence number `seq`, whatever the client's
    /// own count, and waits for the reply carrying `seq`: for checks of
    /// the replay window, which need a number used before.
    pub fn request_with_seq(&mut self, seq: u16, message: &HostMessage) -> Result<DeviceMessage> {
        let mut wire = [0u8; MAX_FRAME_LEN];
        let n = frame::encode(seq, message, &mut wire)
            .map_err(|e| anyhow!("encoding {message:?}: {e:?}"))?;
        self.send_raw(&wire[..n])?;
        self.reply_to(seq, REPLY_TIMEOUT)
            .with_context(|| format!("waiting for the reply to {message:?} (seq {seq})"))
    }

    /// Sends `message` with the next sequence number and returns that number.
    pub fn send(&mut self, message: &HostMessage) -> Result<u16> {
        self.seq = self.seq.wrapping_add(1);
        let mut wire = [0u8; MAX_FRAME_LEN];
        let n = frame::encode(self.seq, message, &mut wire)
            .map_err(|e| anyhow!("encoding {message:?}: {e:?}"))?;
        self.last_sent = wire[..n].to_vec();
        self.send_raw(&wire[..n])?;
        Ok(self.seq)
    }

    /// Sends `messages` as one write, back to back without waiting for any
    /// reply, and returns their sequence numbers. The protocol asks hosts
    /// to wait for each reply; this is for testing a receiver at line rate.
    pub fn send_burst(&mut self, messages: &[HostMessage]) -> Result<Vec<u16>> {
        let mut bytes = Vec::new();
        let mut seqs = Vec::new();
        for message in messages {
            self.seq = self.seq.wrapping_add(1);
            let mut wire = [0u8; MAX_FRAME_LEN];
            let n = frame::encode(self.seq, message, &mut wire)
                .map_err(|e| anyhow!("encoding {message:?}: {e:?}"))?;
            bytes.extend_from_slice(&wire[..n]);
            seqs.push(self.seq);
        }
        self.send_raw(&bytes)?;
        Ok(seqs)
    }

    /// Sends the last frame of [`Client::send`] again, byte for byte, as a
    /// host does whose reply timed out, and waits for the reply to it.
    pub fn retransmit(&mut self) -> Result<DeviceMessage> {
        let frame = self.last_sent.clone();
        if frame.is_empty() {
            bail!("nothing sent yet");
        }
        self.send_raw(&frame)?;
        self.reply_to(self.seq, REPLY_TIMEOUT)
            .context("waiting for the reply to a retransmission")
    }

    /// Writes `bytes` to the line as they are (line noise, hand-made frames).
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<()> {
        let port = self.port()?;
        port.write_all(bytes)
            .context("writing to the serial port")?;
        port.flush().context("flushing the serial port")?;
        Ok(())
    }

    /// The sequence number the next [`Client::send`] will use.
    pub fn next_seq(&self) -> u16 {
        self.seq.wrapping_add(1)
    }

    /// Sends `message` and waits [`REPLY_TIMEOUT`] for the reply to it.
    pub fn request(&mut self, message: &HostMessage) -> Result<DeviceMessage> {
        self.request_within(message, REPLY_TIMEOUT)
    }

    /// Sends `message` and waits up to `timeout` for the reply carrying its
    /// sequence number. Events that arrive meanwhile are kept.
    pub fn request_within(
        &mut self,
        message: &HostMessage,
        timeout: Duration,
    ) -> Result<DeviceMessage> {
        let seq = self.send(message)?;
        self.reply_to(seq, timeout)
            .with_context(|| format!("waiting for the reply to {message:?} (seq {seq})"))
    }

    /// Waits up to `timeout` for the reply to the request sent with `seq`.
    pub fn reply_to(&mut self, seq: u16, timeout: Duration) -> Result<DeviceMessage> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.receive(left)? {
                None => bail!("no reply within {timeout:?}"),
                Some(Ok(frame)) if is_event(&frame.message) => {
                    self.events.push_back((frame.seq, frame.message))
                }
                Some(Ok(frame)) if frame.seq == seq => return Ok(frame.message),
                Some(Ok(_)) => self.stale += 1,
                Some(Err(_)) => self.damaged += 1,
            }
        }
    }

    /// The next event (telemetry or fault), waiting up to `timeout`.
    /// Replies that arrive meanwhile answer nothing pending and are counted
    /// as stale. A zero timeout reads nothing more from the port: it hands
    /// out the events already received (while waiting for replies), so a
    /// loop that drains them ends even under a steady stream.
    pub fn next_event(&mut self, timeout: Duration) -> Result<Option<DeviceMessage>> {
        Ok(self.next_counted_event(timeout)?.map(|(_, event)| event))
    }

    /// Like [`Client::next_event`], with the event counter the event
    /// carries in its header's sequence-number field.
    pub fn next_counted_event(
        &mut self,
        timeout: Duration,
    ) -> Result<Option<(u16, DeviceMessage)>> {
        if let Some(event) = self.events.pop_front() {
            return Ok(Some(event));
        }
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.receive(left)? {
                None => return Ok(None),
                Some(Ok(frame)) if is_event(&frame.message) => {
                    return Ok(Some((frame.seq, frame.message)))
                }
                Some(Ok(_)) => self.stale += 1,
                Some(Err(_)) => self.damaged += 1,
            }
        }
    }

    /// Drops every event received so far.
    pub fn clear_events(&mut self) {
        self.events.clear();
    }

    /// Frames from the device that failed to decode (bad CRC, COBS, ...).
    /// A conforming device on a clean line sends none.
    pub fn damaged_frames(&self) -> usize {
        self.damaged
    }

    /// Replies that matched no request waited for.
    pub fn stale_replies(&self) -> usize {
        self.stale
    }

    /// Sends `message` and fails unless the device acks it.
    pub fn command(&mut self, message: &HostMessage) -> Result<()> {
        match self.request(message)? {
            DeviceMessage::Ack => Ok(()),
            other => bail!("device answered {message:?} with {other:?}"),
        }
    }

    /// Sends `message` and returns the reason of the refusal the device must
    /// answer with; fails if it is accepted.
    pub fn refusal(&mut self, message: &HostMessage) -> Result<NackReason> {
        match self.request(message)? {
            DeviceMessage::Nack(reason) => Ok(reason),
            other => bail!("device accepted {message:?}: {other:?}"),
        }
    }

    /// The device's status.
    pub fn status(&mut self) -> Result<Status> {
        match self.request(&HostMessage::GetStatus)? {
            DeviceMessage::Status(status) => Ok(status),
            other => bail!("device answered GetStatus with {other:?}"),
        }
    }

    /// Uploads and commits program `id`, failing on the first refusal.
    pub fn upload(&mut self, id: u32, segments: &[Segment]) -> Result<()> {
        let count = u16::try_from(segments.len()).context("too many segments")?;
        self.command(&HostMessage::ProgramBegin {
            id,
            segments: count,
            checksum: program_checksum(segments),
        })?;
        for (index, segment) in (0u16..).zip(segments) {
            self.command(&HostMessage::ProgramSegment {
                index,
                segment: *segment,
            })?;
        }
        self.command(&HostMessage::ProgramCommit { id })
    }

    fn port(&mut self) -> Result<&mut TTYPort> {
        self.port.as_mut().context("serial port is closed")
    }

    /// Reads one frame from the line, waiting up to `timeout`. `None` when
    /// nothing complete arrived in time; a zero timeout only decodes bytes
    /// already read.
    fn receive(&mut self, timeout: Duration) -> Result<Option<Received>> {
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(byte) = self.pending.pop_front() {
                if let Some(result) = self.decoder.push::<DeviceMessage>(byte) {
                    return Ok(Some(result));
                }
            }
            // The deadline is checked before every read, not only after a
            // quiet one: under a steady stream (telemetry) a read always
            // finds bytes, and a caller draining with a zero timeout would
            // otherwise never be told that nothing more has arrived.
            if Instant::now() >= deadline {
                return Ok(None);
            }
            let mut buf = [0u8; 256];
            match self.port()?.read(&mut buf) {
                Ok(0) => bail!("serial port closed"),
                Ok(n) => self.pending.extend(&buf[..n]),
                Err(e) if e.kind() == ErrorKind::TimedOut => {}
                // A pty whose other side went away; QEMU exiting looks so.
                Err(e) => return Err(e).context("reading the serial port"),
            }
        }
    }
}

/// Opens `path` at 115200 8N1 (a pty ignores the rate) with a short read
/// timeout, so that waiting loops can watch their own deadlines.
fn open_port(path: &str) -> Result<TTYPort> {
    serialport::new(path, 115_200)
        .timeout(Duration::from_millis(20))
        .open_native()
        .with_context(|| format!("opening serial port {path}"))
}

/// Events carry the device's event counter, not a request's seq.
fn is_event(message: &DeviceMessage) -> bool {
    matches!(
        message,
        DeviceMessage::Telemetry(_) | DeviceMessage::Fault(_)
    )
}
