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

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use helmsman_protocol::{Fault, NackReason, State};
    use std::vec::Vec;

    fn sample(tick: u64) -> Telemetry {
        Telemetry {
            tick,
            state: State::Idle,
            segment: None,
            setpoint_mt: [0.0; 3],
            current_a: [0.0; 3],
        }
    }

    fn record(tick: u64) -> FaultRecord {
        FaultRecord {
            fault: Fault::EmergencyStop,
            tick,
        }
    }

    /// Pops every frame, checking that each is one whole frame of the
    /// length given; their sequence numbers and messages.
    fn drain(o: &mut Outbox) -> Vec<(u16, DeviceMessage)> {
        let mut out = [0u8; MAX_FRAME_LEN];
        let mut frames = Vec::new();
        while let Some(n) = o.pop(&mut out) {
            let mut d = frame::Decoder::new();
            let mut decoded = Vec::new();
            for &b in &out[..n] {
                if let Some(f) = d.push::<DeviceMessage>(b) {
                    decoded.push(f.unwrap());
                }
            }
            assert_eq!(decoded.len(), 1);
            assert_eq!(out[n - 1], 0, "the frame ends at its delimiter");
            let f = decoded.remove(0);
            frames.push((f.seq, f.message));
        }
        assert!(o.is_empty());
        frames
    }

    #[test]
    fn replies_go_first_then_fault_events_then_the_latest_telemetry() {
        let mut o = Outbox::new();
        assert!(o.is_empty());
        assert_eq!(o.pop(&mut [0u8; MAX_FRAME_LEN]), None);
        o.telemetry(sample(1)); // event 0, replaced below
        o.fault(record(2)); // event 1
        o.reply(7, DeviceMessage::Ack);
        o.telemetry(sample(3)); // event 2
        o.reply_first(9, DeviceMessage::Nack(NackReason::Busy));
        assert_eq!(o.dropped(), 1, "the replaced sample");
        assert_eq!(
            drain(&mut o),
            [
                (9, DeviceMessage::Nack(NackReason::Busy)),
                (7, DeviceMessage::Ack),
                (1, DeviceMessage::Fault(record(2))),
                (2, DeviceMessage::Telemetry(sample(3))),
            ]
        );
        assert_eq!(o.dropped(), 1);
    }

    #[test]
    fn each_queue_alone_is_something_to_send() {
        let mut o = Outbox::default();
        o.fault(record(5));
        assert!(!o.is_empty());
        assert_eq!(drain(&mut o), [(0, DeviceMessage::Fault(record(5)))]);
        o.telemetry(sample(6));
        assert!(!o.is_empty());
        assert_eq!(drain(&mut o), [(1, DeviceMessage::Telemetry(sample(6)))]);
        o.reply(3, DeviceMessage::Ack);
        assert!(!o.is_empty());
        assert_eq!(drain(&mut o), [(3, DeviceMessage::Ack)]);
        assert_eq!(o.dropped(), 0);
    }

    #[test]
    fn a_full_queue_drops_the_oldest_reply_or_for_a_stop_the_newest_and_counts_each() {
        let mut o = Outbox::new();
        for seq in 0..=REPLY_CAPACITY as u16 {
            o.reply(seq, DeviceMessage::Ack);
        }
        assert_eq!(o.dropped(), 1);
        // An emergency stop's answer goes in front; the newest reply makes
        // room for it.
        o.reply_first(100, DeviceMessage::Ack);
        assert_eq!(o.dropped(), 2);
        let seqs: Vec<u16> = drain(&mut o).into_iter().map(|(s, _)| s).collect();
        let mut expected = std::vec![100];
        expected.extend(1..REPLY_CAPACITY as u16);
        assert_eq!(seqs, expected);
    }

    #[test]
    fn a_full_fault_queue_drops_the_oldest_event_and_leaves_a_gap() {
        let mut o = Outbox::new();
        for tick in 0..=FAULT_CAPACITY as u64 {
            o.fault(record(tick));
        }
        assert_eq!(o.dropped(), 1);
        let events = drain(&mut o);
        let expected: Vec<_> = (1..=FAULT_CAPACITY as u16)
            .map(|k| (k, DeviceMessage::Fault(record(u64::from(k)))))
            .collect();
        assert_eq!(events, expected);
    }
}
