//! The program store: atomic upload of segments, and the committed program.
//!
//! Two banks of `N` segments: uploads go to the staging bank while the
//! committed program stays intact in the other, and a commit that checks
//! out swaps the banks. A partial, corrupt or refused upload therefore
//! never replaces what runs, and never runs itself.

use helmsman_protocol::segment::ProgramChecksum;
use helmsman_protocol::{Field, NackReason, Segment, Waveform};

use crate::config::Config;
use crate::limiter;

/// An empty slot.
const EMPTY: Segment = Segment {
    duration_us: 1,
    repeat: 1,
    axes: [Waveform::ZERO; 3],
};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Upload {
    id: u32,
    count: u16,
    checksum: u32,
}

/// The device's program storage, `N` segments per program.
pub struct ProgramStore<const N: usize> {
    banks: [[Segment; N]; 2],
    received: [bool; N],
    /// Index of the bank holding the committed program.
    live: usize,
    committed: Option<(u32, u16)>,
    upload: Option<Upload>,
}

impl<const N: usize> Default for ProgramStore<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> ProgramStore<N> {
    /// An empty store.
    pub const fn new() -> Self {
        ProgramStore {
            banks: [[EMPTY; N]; 2],
            received: [false; N],
            live: 0,
            committed: None,
            upload: None,
        }
    }

    /// The most segments in one program (saturated to `u16::MAX`).
    pub fn capacity(&self) -> u16 {
        u16::try_from(N).unwrap_or(u16::MAX)
    }

    /// The committed program's id.
    pub fn committed_id(&self) -> Option<u32> {
        self.committed.map(|(id, _)| id)
    }

    /// The committed program's segments if its id is `id`.
    pub fn program(&self, id: u32) -> Option<&[Segment]> {
        match self.committed {
            Some((cid, len)) if cid == id => self.banks.get(self.live)?.get(..len as usize),
            _ => None,
        }
    }

    /// The committed program's segments (empty if none).
    #[inline]
    pub fn committed(&self) -> &[Segment] {
        let len = self.committed.map_or(0, |(_, len)| len as usize);
        self.banks
            .get(self.live)
            .and_then(|b| b.get(..len))
            .unwrap_or(&[])
    }

    /// `ProgramBegin`: starts an upload, discarding any uncommitted one.
    pub fn begin(&mut self, id: u32, count: u16, checksum: u32) -> Result<(), NackReason> {
        if count == 0 {
            return Err(NackReason::InvalidValue {
                field: Field::SegmentCount,
                axis: None,
            });
        }
        if count as usize > N {
            return Err(NackReason::ProgramTooLarge {
                capacity: self.capacity(),
            });
        }
        self.received = [false; N];
        self.upload = Some(Upload {
            id,
            count,
            checksum,
        });
        Ok(())
    }

    /// `ProgramSegment`: checks the segment against the device's limits and
    /// stores it at `index`. A segment sent again replaces the earlier copy.
    pub fn segment(
        &mut self,
        config: &Config,
        index: u16,
        segment: &Segment,
    ) -> Result<(), NackReason> {
        let Some(up) = self.upload else {
            return Err(NackReason::BadSequence);
        };
        if index >= up.count {
            return Err(NackReason::BadSequence);
        }
        limiter::check_segment(config, segment)?;
        let staging = 1 - self.live.min(1);
        let slot = self
            .banks
            .get_mut(staging)
            .and_then(|b| b.get_mut(index as usize))
            .ok_or(NackReason::BadSequence)?;
        *slot = *segment;
        if let Some(r) = self.received.get_mut(index as usize) {
            *r = true;
        }
        Ok(())
    }

    /// `ProgramCommit`: requires every segment and the announced checksum.
    /// On success the upload becomes the committed program; a commit that
    /// fails (a missing segment, a checksum mismatch) discards the upload,
    /// as the protocol specifies. A commit for another id than the upload's
    /// is refused and leaves the upload alone.
    pub fn commit(&mut self, id: u32) -> Result<(), NackReason> {
        let up = match self.upload {
            Some(up) if up.id == id => up,
            _ => return Err(NackReason::BadSequence),
        };
        let count = up.count as usize;
        if let Some(missing) = self.received.iter().take(count).position(|r| !r) {
            self.upload = None;
            return Err(NackReason::IncompleteProgram {
                missing: missing as u16,
            });
        }
        let staging = 1 - self.live.min(1);
        let mut sum = ProgramChecksum::new();
        for s in self
            .banks
            .get(staging)
            .map_or(&[][..], |b| b.get(..count).unwrap_or(&[]))
        {
            sum.update(s);
        }
        let computed = sum.finish();
        if computed != up.checksum {
            self.upload = None;
            return Err(NackReason::ChecksumMismatch {
                expected: up.checksum,
                computed,
            });
        }
        self.live = staging;
        self.committed = Some((up.id, up.count));
        self.upload = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use helmsman_protocol::segment::program_checksum;

    fn seg(mt: f32) -> Segment {
        Segment {
            duration_us: 1_000,
            repeat: 1,
            axes: [Waveform::constant(mt), Waveform::ZERO, Waveform::ZERO],
        }
    }

    #[test]
    fn out_of_order_and_repeated_segments_commit() {
        let c = Config::default();
        let mut p = ProgramStore::<4>::new();
        let prog = [seg(1.0), seg(2.0), seg(3.0)];
        p.begin(7, 3, program_checksum(&prog)).unwrap();
        for i in [2u16, 0, 2, 1] {
            p.segment(&c, i, &prog[i as usize]).unwrap();
        }
        p.commit(7).unwrap();
        assert_eq!(p.program(7), Some(&prog[..]));
        assert_eq!(p.program(8), None);
    }

    /// A store with program 1, of one segment, committed.
    fn one_committed() -> (Config, ProgramStore<4>, [Segment; 1]) {
        let c = Config::default();
        let mut p = ProgramStore::<4>::new();
        let a = [seg(1.0)];
        p.begin(1, 1, program_checksum(&a)).unwrap();
        p.segment(&c, 0, &a[0]).unwrap();
        p.commit(1).unwrap();
        (c, p, a)
    }

    #[test]
    fn missing_bad_and_corrupt_uploads_never_replace_the_committed_program() {
        let (c, mut p, a) = one_committed();

        let b = [seg(4.0), seg(5.0)];
        p.begin(2, 2, program_checksum(&b)).unwrap();
        p.segment(&c, 1, &b[1]).unwrap();
        assert_eq!(
            p.commit(2),
            Err(NackReason::IncompleteProgram { missing: 0 })
        );
        // The incomplete upload is gone; start again.
        assert_eq!(p.segment(&c, 0, &b[0]), Err(NackReason::BadSequence));
        p.begin(2, 2, program_checksum(&b)).unwrap();
        p.segment(&c, 1, &b[1]).unwrap();
        // Out of limits: refused, not stored.
        assert!(matches!(
            p.segment(&c, 0, &seg(40.0)),
            Err(NackReason::LimitExceeded { .. })
        ));
        assert_eq!(p.segment(&c, 2, &b[0]), Err(NackReason::BadSequence));
        // A segment that differs from what the checksum covers.
        p.segment(&c, 0, &seg(4.5)).unwrap();
        assert!(matches!(
            p.commit(2),
            Err(NackReason::ChecksumMismatch { .. })
        ));
        // The upload is gone, the old program intact.
        assert_eq!(p.commit(2), Err(NackReason::BadSequence));
        assert_eq!(p.program(1), Some(&a[..]));
        assert_eq!(p.committed_id(), Some(1));
    }

    #[test]
    fn a_program_of_exactly_the_capacity_commits() {
        let c = Config::default();
        let mut p = ProgramStore::<4>::new();
        let prog = [seg(1.0), seg(2.0), seg(3.0), seg(4.0)];
        p.begin(9, 4, program_checksum(&prog)).unwrap();
        for (i, s) in prog.iter().enumerate() {
            p.segment(&c, i as u16, s).unwrap();
        }
        p.commit(9).unwrap();
        assert_eq!(p.program(9), Some(&prog[..]));
    }

    #[test]
    fn a_commit_for_another_id_is_refused_and_leaves_the_upload_alone() {
        let (c, mut p, a) = one_committed();

        let b = [seg(2.0), seg(3.0)];
        p.begin(2, 2, program_checksum(&b)).unwrap();
        p.segment(&c, 0, &b[0]).unwrap();
        p.segment(&c, 1, &b[1]).unwrap();
        assert_eq!(p.commit(3), Err(NackReason::BadSequence));
        // Nothing changed: the old program is still the committed one,
        // and the upload still commits under its own id.
        assert_eq!(p.committed_id(), Some(1));
        assert_eq!(p.program(1), Some(&a[..]));
        assert_eq!(p.program(3), None);
        p.commit(2).unwrap();
        assert_eq!(p.committed_id(), Some(2));
        assert_eq!(p.program(2), Some(&b[..]));
    }

    #[test]
    fn begin_checks_counts() {
        let mut p = ProgramStore::<4>::new();
        assert_eq!(
            p.begin(1, 5, 0),
            Err(NackReason::ProgramTooLarge { capacity: 4 })
        );
        assert!(matches!(
            p.begin(1, 0, 0),
            Err(NackReason::InvalidValue {
                field: Field::SegmentCount,
                ..
            })
        ));
        assert_eq!(p.commit(1), Err(NackReason::BadSequence));
        assert_eq!(
            p.segment(&Config::default(), 0, &seg(0.0)),
            Err(NackReason::BadSequence)
        );
    }
}
