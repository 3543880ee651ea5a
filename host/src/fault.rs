//! Fault injection: a wrapper over any byte stream that damages, loses,
//! repeats, reorders and delays what passes through it, and can cut the
//! line in the middle of a frame.
//!
//! Everything is driven by a seeded generator, so a failing run is
//! reproduced exactly by its seed. The byte-level core is [`Injector`]
//! (synchronous, no runtime: usable over a plain `Read + Write` too); [`wrap`]
//! puts one injector on each direction of an `AsyncRead + AsyncWrite` stream
//! and hands back a stream the client can use as if it were the port.
//!
//! A *frame* here is what the protocol calls one: the bytes up to and
//! including a `0x00`. Frame-level faults (drop, duplicate, reorder) are
//! decided on the frames the sender wrote; byte-level faults (bit flips,
//! dropped bytes) then hit any byte, delimiters included, so a flip can
//! also merge two frames or split one, as line noise does.
//!
//! [`Gaps`] counts events lost on the way from the device's event counter,
//! the way a host notices what the line swallowed.
//!
//! ```
//! use helmsman_host::fault::{Faults, Injector};
//!
//! let faults = Faults { bit_flip: 1.0, ..Faults::NONE };
//! let mut line = Injector::new(faults, 7);
//! let out = line.push(&[1, 2, 3, 0]);
//! assert_eq!(out.len(), 1);
//! assert_ne!(out[0], vec![1, 2, 3, 0]);
//! assert_eq!(line.stats().bits_flipped, 4);
//! ```

use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt, DuplexStream};
use tokio::sync::watch;

/// What goes wrong on one direction of a line, as rates and limits.
///
/// Probabilities are per byte (`bit_flip`, `drop_byte`) or per frame (the
/// others), each in `0.0..=1.0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Faults {
    /// Probability that a byte has one of its bits flipped.
    pub bit_flip: f64,
    /// Probability that a byte is lost.
    pub drop_byte: f64,
    /// Probability that a whole frame is lost.
    pub drop_frame: f64,
    /// Probability that a frame is delivered twice in a row.
    pub duplicate_frame: f64,
    /// Probability that a frame is held back and delivered after the next
    /// one (or when the line falls idle, see [`wrap`]).
    pub reorder_frame: f64,
    /// Each frame is delayed by a random time up to this (order kept).
    pub max_delay: Duration,
    /// Cut the line once this many bytes have been written into this
    /// direction: the bytes before the cut are delivered, then both
    /// directions close. Counted on the sender's bytes, so it usually falls
    /// inside a frame.
    pub disconnect_after: Option<u64>,
}

impl Faults {
    /// A clean line.
    pub const NONE: Faults = Faults {
        bit_flip: 0.0,
        drop_byte: 0.0,
        drop_frame: 0.0,
        duplicate_frame: 0.0,
        reorder_frame: 0.0,
        max_delay: Duration::ZERO,
        disconnect_after: None,
    };
}

impl Default for Faults {
    fn default() -> Self {
        Faults::NONE
    }
}

/// What an [`Injector`] did so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Bytes the sender wrote.
    pub bytes_in: u64,
    /// Bytes delivered to the receiver.
    pub bytes_out: u64,
    /// Complete frames the sender wrote.
    pub frames_in: u64,
    /// Bits flipped.
    pub bits_flipped: u64,
    /// Bytes lost.
    pub bytes_dropped: u64,
    /// Frames lost whole.
    pub frames_dropped: u64,
    /// Frames that reached the receiver with at least one byte flipped or lost.
    pub frames_damaged: u64,
    /// Frames delivered twice.
    pub frames_duplicated: u64,
    /// Frames delivered after the frame that followed them.
    pub frames_reordered: u64,
    /// Whether the line was cut.
    pub disconnected: bool,
}

impl Stats {
    /// Every fault injected, counted once each (a flipped bit, a lost byte,
    /// a lost, repeated or reordered frame, the cut).
    pub fn faults(&self) -> u64 {
        self.bits_flipped
            + self.bytes_dropped
            + self.frames_dropped
            + self.frames_duplicated
            + self.frames_reordered
            + u64::from(self.disconnected)
    }
}

/// SplitMix64: tiny, seedable, and good enough to spread faults evenly;
/// nothing here needs a cryptographic generator.
#[derive(Debug, Clone)]
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0.0..1.0`.
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.unit() < p
    }

    fn below(&mut self, n: u64) -> u64 {
        if n == 0 {
            0
        } else {
            self.next_u64() % n
        }
    }
}

/// The fault injector of one direction of a line.
///
/// Bytes go in with [`Injector::push`] and come out as the chunks the
/// receiver gets, in order. A frame is passed on only once its delimiter
/// arrived, except at a cut, where the partial frame is passed on up to the
/// cut.
#[derive(Debug, Clone)]
pub struct Injector {
    faults: Faults,
    rng: Rng,
    partial: Vec<u8>,
    held: Option<Vec<u8>>,
    stats: Stats,
}

impl Injector {
    /// An injector for `faults`, seeded with `seed`.
    pub fn new(faults: Faults, seed: u64) -> Injector {
        Injector {
            faults,
            rng: Rng(seed),
            partial: Vec::new(),
            held: None,
            stats: Stats::default(),
        }
    }

    /// What was injected so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Whether the line has been cut; nothing passes after that.
    pub fn is_cut(&self) -> bool {
        self.stats.disconnected
    }

    /// A random delay for the next frame, up to [`Faults::max_delay`].
    pub fn delay(&mut self) -> Duration {
        let max = self.faults.max_delay.as_micros() as u64;
        Duration::from_micros(self.rng.below(max + 1))
    }

    /// Feeds bytes the sender wrote; returns what reaches the receiver now,
    /// one chunk per delivered frame (or partial frame at a cut).
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        for &b in bytes {
            if self.is_cut() {
                break;
            }
            self.stats.bytes_in += 1;
            self.partial.push(b);
            let at_cut = self
                .faults
                .disconnect_after
                .is_some_and(|n| self.stats.bytes_in >= n);
            if b == 0 {
                let frame = std::mem::take(&mut self.partial);
                self.stats.frames_in += 1;
                self.frame(frame, &mut out);
            }
            if at_cut {
                // The bytes before the cut still go out, a held frame
                // included (it was sent before them), then nothing more.
                if let Some(h) = self.held.take() {
                    self.deliver(h, &mut out);
                }
                let tail = std::mem::take(&mut self.partial);
                if !tail.is_empty() {
                    let (tail, _) = self.damage(tail);
                    self.deliver(tail, &mut out);
                }
                self.stats.disconnected = true;
            }
        }
        out
    }

    /// Releases a frame held back for reordering, if any (the line fell
    /// idle, so nothing overtakes it).
    pub fn flush(&mut self) -> Option<Vec<u8>> {
        let h = self.held.take()?;
        self.stats.bytes_out += h.len() as u64;
        Some(h)
    }

    fn frame(&mut self, frame: Vec<u8>, out: &mut Vec<Vec<u8>>) {
        if self.rng.chance(self.faults.drop_frame) {
            self.stats.frames_dropped += 1;
            return;
        }
        let (frame, damaged) = self.damage(frame);
        if damaged {
            self.stats.frames_damaged += 1;
        }
        if self.rng.chance(self.faults.duplicate_frame) {
            self.stats.frames_duplicated += 1;
            self.deliver(frame.clone(), out);
        }
        if self.held.is_none() && self.rng.chance(self.faults.reorder_frame) {
            self.held = Some(frame);
            return;
        }
        self.deliver(frame, out);
        if let Some(h) = self.held.take() {
            self.stats.frames_reordered += 1;
            self.deliver(h, out);
        }
    }

    /// Flips bits and drops bytes; says whether anything changed.
    fn damage(&mut self, frame: Vec<u8>) -> (Vec<u8>, bool) {
        let mut damaged = false;
        let mut kept = Vec::with_capacity(frame.len());
        for mut b in frame {
            if self.rng.chance(self.faults.drop_byte) {
                self.stats.bytes_dropped += 1;
                damaged = true;
                continue;
            }
            if self.rng.chance(self.faults.bit_flip) {
                b ^= 1 << self.rng.below(8);
                self.stats.bits_flipped += 1;
                damaged = true;
            }
            kept.push(b);
        }
        (kept, damaged)
    }

    fn deliver(&mut self, chunk: Vec<u8>, out: &mut Vec<Vec<u8>>) {
        if chunk.is_empty() {
            return;
        }
        self.stats.bytes_out += chunk.len() as u64;
        out.push(chunk);
    }
}

/// The live statistics of both directions of a wrapped stream.
#[derive(Debug, Clone, Default)]
pub struct LineStats {
    to_device: Arc<Mutex<Stats>>,
    from_device: Arc<Mutex<Stats>>,
}

impl LineStats {
    /// What was injected into the bytes written by the host.
    pub fn to_device(&self) -> Stats {
        *self.to_device.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// What was injected into the bytes written by the device.
    pub fn from_device(&self) -> Stats {
        *self.from_device.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// How long a direction must be idle before a frame held back for
/// reordering is let go (so a lone request is late, not lost). Longer than
/// a short client timeout on purpose: then the retransmission overtakes the
/// held original, which is the reordering a one-request-at-a-time client
/// can meet at all.
pub const HOLD_RELEASE: Duration = Duration::from_millis(100);

/// Wraps `inner` (the device's end of a link: a port, a pty, an in-memory
/// stream) with `to_device` faults on what the host writes and
/// `from_device` faults on what it reads. Returns the host's end of the
/// faulty line and its statistics. Must be called inside a tokio runtime:
/// two tasks pump the bytes, and end when either side closes or the line is
/// cut (the host then reads end of stream, and `inner` is dropped).
pub fn wrap<S>(
    inner: S,
    to_device: Faults,
    from_device: Faults,
    seed: u64,
) -> (DuplexStream, LineStats)
where
    S: AsyncRead + AsyncWrite + Send + 'static,
{
    let (host, far) = tokio::io::duplex(64 * 1024);
    let (far_rd, far_wr) = tokio::io::split(far);
    let (in_rd, in_wr) = tokio::io::split(inner);
    let stats = LineStats::default();
    let (cut, _) = watch::channel(false);
    let cut = Arc::new(cut);
    tokio::spawn(pump(
        far_rd,
        in_wr,
        Injector::new(to_device, seed),
        stats.to_device.clone(),
        cut.clone(),
    ));
    tokio::spawn(pump(
        in_rd,
        far_wr,
        // A different stream of numbers for the other direction.
        Injector::new(from_device, seed ^ 0xD1B5_4A32_D192_ED03),
        stats.from_device.clone(),
        cut,
    ));
    (host, stats)
}

async fn pump<R, W>(
    mut from: R,
    mut to: W,
    mut injector: Injector,
    stats: Arc<Mutex<Stats>>,
    cut: Arc<watch::Sender<bool>>,
) where
    R: AsyncRead + Unpin,
    W: AsyncWrite + Unpin,
{
    let mut cut_rx = cut.subscribe();
    let mut buf = [0u8; 1024];
    loop {
        let step = tokio::select! {
            r = from.read(&mut buf) => match r {
                Ok(0) | Err(_) => break,
                Ok(n) => Some(n),
            },
            _ = tokio::time::sleep(HOLD_RELEASE) => None,
            r = cut_rx.wait_for(|c| *c) => {
                let _ = r.map(|_| ());
                break;
            }
        };
        let Some(n) = step else {
            if let Some(frame) = injector.flush() {
                if to.write_all(&frame).await.is_err() {
                    break;
                }
                let _ = to.flush().await;
            }
            publish(&stats, &injector);
            continue;
        };
        let chunks = injector.push(&buf[..n]);
        publish(&stats, &injector);
        let mut failed = false;
        for chunk in chunks {
            let d = injector.delay();
            if !d.is_zero() {
                tokio::time::sleep(d).await;
            }
            if to.write_all(&chunk).await.is_err() || to.flush().await.is_err() {
                failed = true;
                break;
            }
        }
        if failed || injector.is_cut() {
            break;
        }
    }
    publish(&stats, &injector);
    // Either side ending ends the whole line, as an unplugged cable does.
    let _ = cut.send(true);
    let _ = to.shutdown().await;
}

fn publish(stats: &Mutex<Stats>, injector: &Injector) {
    *stats.lock().unwrap_or_else(|e| e.into_inner()) = injector.stats();
}

/// Counts events lost on the way, from the device's event counter (which
/// grows by one per event sent and wraps at 65535).
///
/// An event that arrives after a later one (reordered) fills the gap it
/// left instead of counting as a jump back of 65535; one seen before
/// (repeated) counts as nothing. Both are recognised within the last
/// [`Gaps::WINDOW`] counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Gaps {
    last: Option<u16>,
    /// Bit `i` set: counter `last - i` was received.
    seen: u64,
    received: u64,
    lost: u64,
    gaps: u64,
}

impl Gaps {
    /// How far back a late or repeated event is recognised.
    pub const WINDOW: u16 = 64;

    /// No events seen yet.
    pub fn new() -> Gaps {
        Gaps::default()
    }

    /// Notes an event with `counter`; returns how many events were missed
    /// just before it.
    pub fn push(&mut self, counter: u16) -> u64 {
        let Some(last) = self.last else {
            self.last = Some(counter);
            self.seen = 1;
            self.received = 1;
            return 0;
        };
        let ahead = counter.wrapping_sub(last);
        if ahead == 0 {
            return 0;
        }
        if ahead >= 0x8000 {
            // Behind the newest: late, or a repeat of an older one.
            let back = last.wrapping_sub(counter);
            if back < Self::WINDOW && self.seen & (1 << back) == 0 {
                self.seen |= 1 << back;
                self.received += 1;
                self.lost = self.lost.saturating_sub(1);
            }
            return 0;
        }
        let missed = u64::from(ahead - 1);
        self.seen = if ahead < Self::WINDOW {
            (self.seen << ahead) | 1
        } else {
            1
        };
        self.last = Some(counter);
        self.received += 1;
        self.lost += missed;
        if missed > 0 {
            self.gaps += 1;
        }
        missed
    }

    /// Whether `counter` was already received (within [`Gaps::WINDOW`] of
    /// the newest): a repeated frame, to be ignored.
    pub fn seen(&self, counter: u16) -> bool {
        let Some(last) = self.last else {
            return false;
        };
        let back = last.wrapping_sub(counter);
        back < Self::WINDOW && self.seen & (1 << back) != 0
    }

    /// Events received (repeats not counted).
    pub fn received(&self) -> u64 {
        self.received
    }

    /// Events missed between the first and the last one received.
    pub fn lost(&self) -> u64 {
        self.lost
    }

    /// Number of forward jumps in the counter (a late arrival may later
    /// fill one partly or wholly).
    pub fn gaps(&self) -> u64 {
        self.gaps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(n: usize) -> Vec<u8> {
        (0..n)
            .flat_map(|i| [(i % 250) as u8 + 1, 0xAA, 0])
            .collect()
    }

    #[test]
    fn a_clean_line_passes_every_byte_in_order() {
        let mut line = Injector::new(Faults::NONE, 1);
        let input = frames(50);
        let out: Vec<u8> = line.push(&input).concat();
        assert_eq!(out, input);
        assert_eq!(line.stats().faults(), 0);
        assert_eq!(line.stats().frames_in, 50);
    }

    #[test]
    fn the_same_seed_injects_the_same_faults() {
        let faults = Faults {
            bit_flip: 0.05,
            drop_frame: 0.1,
            duplicate_frame: 0.1,
            reorder_frame: 0.1,
            ..Faults::NONE
        };
        let run = |seed| Injector::new(faults, seed).push(&frames(200));
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn rates_are_honoured_roughly() {
        let faults = Faults {
            drop_frame: 0.2,
            ..Faults::NONE
        };
        let mut line = Injector::new(faults, 9);
        line.push(&frames(5000));
        let dropped = line.stats().frames_dropped as f64 / 5000.0;
        assert!((0.17..0.23).contains(&dropped), "{dropped}");
    }

    #[test]
    fn duplicates_and_reorders_keep_every_frame_intact() {
        let faults = Faults {
            duplicate_frame: 0.3,
            reorder_frame: 0.3,
            ..Faults::NONE
        };
        let mut line = Injector::new(faults, 5);
        let mut out = line.push(&frames(100));
        out.extend(line.flush());
        let s = line.stats();
        assert!(s.frames_duplicated > 0 && s.frames_reordered > 0, "{s:?}");
        assert_eq!(out.len() as u64, 100 + s.frames_duplicated);
        let mut firsts: Vec<u8> = out.iter().map(|f| f[0]).collect();
        assert_ne!(firsts, {
            let mut sorted = firsts.clone();
            sorted.sort();
            sorted
        });
        firsts.sort();
        firsts.dedup();
        assert_eq!(firsts, (1..=100).collect::<Vec<u8>>());
    }

    #[test]
    fn a_cut_delivers_the_bytes_before_it_and_nothing_after() {
        let faults = Faults {
            disconnect_after: Some(7),
            ..Faults::NONE
        };
        let mut line = Injector::new(faults, 0);
        let input = frames(5);
        let out: Vec<u8> = line.push(&input).concat();
        assert_eq!(out, input[..7]);
        assert!(line.is_cut());
        assert!(line.push(&input).is_empty());
    }

    #[test]
    fn gaps_are_counted_across_the_wrap() {
        let mut g = Gaps::new();
        for c in [65533u16, 65534, 1, 1, 2, 5] {
            g.push(c);
        }
        // Missing: 65535, 0 and 3, 4; the repeated 1 is not an event.
        assert_eq!((g.received(), g.lost(), g.gaps()), (5, 4, 2));
        // 3 arrives late and fills its gap; 1 again is still a repeat.
        g.push(3);
        g.push(1);
        assert_eq!((g.received(), g.lost()), (6, 3));
        assert!(g.seen(3) && g.seen(65533) && !g.seen(4) && !g.seen(6));
    }
}
