//! The device's bounded transmit queues: replies, fault events, telemetry.
//!
//! Replies go first (in order, except an emergency stop's, which goes to the
//! front), then fault events, then the latest telemetry sample. Everything
//! is fixed-size: when the host does not read, the oldest reply is dropped
//! (the host's retry of the same frame gets the cached answer again), and a
//! newer telemetry sample replaces an unsent one. Events carry the device's
//! event counter, taken when the event is created, so a dropped one shows
//! as a gap.

use heapless::Deque;
use helmsman_protocol::{frame, DeviceMessage, FaultRecord, Telemetry, MAX_FRAME_LEN};

/// Replies held while the host does not read.
pub const REPLY_CAPACITY: usize = 8;
/// Fault events held while the host does not read.
pub const FAULT_CAPACITY: usize = 4;

/// The transmit queues.
pub struct Outbox {
    replies: Deque<(u16, DeviceMessage), REPLY_CAPACITY>,
    faults: Deque<(u16, FaultRecord), FAULT_CAPACITY>,
    telemetry: Option<(u16, Telemetry)>,
    event_seq: u16,
    dropped: u32,
}

impl Default for Outbox {
    fn default() -> Self {
        Self::new()
    }
}

impl Outbox {
    /// Empty queues.
    pub const fn new() -> Self {
        Outbox {
            replies: Deque::new(),
            faults: Deque::new(),
            telemetry: None,
            event_seq: 0,
            dropped: 0,
        }
    }

    /// Whether nothing is queued.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.replies.is_empty() && self.faults.is_empty() && self.telemetry.is_none()
    }

    /// Frames dropped because a queue was full (or replaced, for telemetry).
    pub fn dropped(&self) -> u32 {
        self.dropped
    }

    fn next_event_seq(&mut self) -> u16 {
        let s = self.event_seq;
        self.event_seq = self.event_seq.wrapping_add(1);
        s
    }

    /// Queues a reply, dropping the oldest if full.
    pub fn reply(&mut self, seq: u16, message: DeviceMessage) {
        if self.replies.is_full() {
            self.replies.pop_front();
            self.dropped = self.dropped.saturating_add(1);
        }
        let _ = self.replies.push_back((seq, message));
    }

    /// Queues a reply ahead of every other, dropping the newest if full.
    pub fn reply_first(&mut self, seq: u16, message: DeviceMessage) {
        if self.replies.is_full() {
            self.replies.pop_back();
            self.dropped = self.dropped.saturating_add(1);
        }
        let _ = self.replies.push_front((seq, message));
    }

    /// Queues a fault event, dropping the oldest if full.
    pub fn fault(&mut self, record: FaultRecord) {
        let seq = self.next_event_seq();
        if self.faults.is_full() {
            self.faults.pop_front();
            self.dropped = self.dropped.saturating_add(1);
        }
        let _ = self.faults.push_back((seq, record));
    }

    /// Offers a telemetry sample, replacing an unsent one.
    pub fn telemetry(&mut self, sample: Telemetry) {
        let seq = self.next_event_seq();
        if self.telemetry.is_some() {
            self.dropped = self.dropped.saturating_add(1);
        }
        self.telemetry = Some((seq, sample));
    }

    /// Encodes the next frame into `out`; its length, or `None` if nothing
    /// is queued.
    #[inline]
    pub fn pop(&mut self, out: &mut [u8; MAX_FRAME_LEN]) -> Option<usize> {
        // Asked at every tick and nearly always empty: answer that inline,
        // without the frame of the function that moves a message-sized
        // `Option` out of each queue.
        if self.is_empty() {
            return None;
        }
        self.pop_queued(out)
    }

    #[inline(never)]
    fn pop_queued(&mut self, out: &mut [u8; MAX_FRAME_LEN]) -> Option<usize> {
        loop {
            let (seq, message) = if let Some(r) = self.replies.pop_front() {
                r
            } else if let Some((seq, f)) = self.faults.pop_front() {
                (seq, DeviceMessage::Fault(f))
            } else if let Some((seq, t)) = self.telemetry.take() {
                (seq, DeviceMessage::Telemetry(t))
            } else {
                return None;
            };
            // Every device message fits a frame; one that did not would be
            // skipped rather than block the queue.
            if let Ok(n) = frame::encode(seq, &message, out) {
                return Some(n);
            }
            self.dropped = self.dropped.saturating_add(1);
        }
    }
}
