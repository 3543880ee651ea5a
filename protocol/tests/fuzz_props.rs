//! Fuzzing the frame decoder with proptest (the cargo-fuzz target
//! `fuzz/fuzz_targets/frame_decoder.rs` does the same, longer): arbitrary
//! bytes, and real frames with bytes flipped, cut or spliced, never panic,
//! never yield a message from anything but an intact frame, and the decoder
//! always recovers at the next delimiter. Its memory is its fixed buffer.
//!
//! Case counts are set for a short run inside `cargo test`; raise them with
//! `PROPTEST_CASES=1000000 cargo test -p helmsman-protocol --test fuzz_props`.

use helmsman_protocol::frame::{self, Decoder};
use helmsman_protocol::{DeviceMessage, Frame, FrameError, HostMessage, MAX_FRAME_LEN};
use proptest::prelude::*;

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|c| c.parse().ok())
            .unwrap_or(cases),
        ..ProptestConfig::default()
    }
}

/// Feeds `bytes`, returns what came out.
fn decode<M: serde::de::DeserializeOwned + helmsman_protocol::Kinds>(
    d: &mut Decoder,
    bytes: &[u8],
) -> Vec<Result<Frame<M>, FrameError>> {
    bytes.iter().filter_map(|&b| d.push::<M>(b)).collect()
}

/// A valid host frame from a small menu, with its message.
fn host_frame() -> impl Strategy<Value = (Vec<u8>, HostMessage)> {
    let message = prop_oneof![
        Just(HostMessage::Ping),
        Just(HostMessage::EmergencyStop),
        any::<u16>().prop_map(|rate_hz| HostMessage::Subscribe { rate_hz }),
        (any::<u32>(), any::<u16>(), any::<u32>()).prop_map(|(id, segments, checksum)| {
            HostMessage::ProgramBegin {
                id,
                segments,
                checksum,
            }
        }),
        prop::array::uniform3(-40.0f32..40.0).prop_map(|v| HostMessage::SetWaveforms {
            axes: v.map(helmsman_protocol::Waveform::constant)
        }),
    ];
    (any::<u16>(), message).prop_map(|(seq, m)| {
        let mut wire = [0u8; MAX_FRAME_LEN];
        let n = frame::encode(seq, &m, &mut wire).expect("fits");
        (wire[..n].to_vec(), m)
    })
}

proptest! {
    #![proptest_config(config(20_000))]

    /// Random bytes: no panic; whatever decodes is a message whose frame
    /// passed the CRC (astronomically rare for random input, and then it
    /// must still be a whole message).
    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..1200)) {
        let mut d = Decoder::new();
        let host = decode::<HostMessage>(&mut d, &bytes);
        let mut d = Decoder::new();
        let dev = decode::<DeviceMessage>(&mut d, &bytes);
        let frames = bytes.iter().filter(|&&b| b == 0).count();
        prop_assert!(host.len() <= frames && dev.len() <= frames);
    }

    /// A real frame with one to eight bits flipped is rejected (a CRC-32
    /// detects every error of up to three bits in frames this short, and
    /// more with probability 1 - 2^-32), or the flips cancelled out.
    #[test]
    fn flipped_bits_are_rejected(
        (wire, message) in host_frame(),
        flips in prop::collection::vec((any::<prop::sample::Index>(), 0u8..8), 1..8),
    ) {
        let mut bad = wire.clone();
        for (i, bit) in &flips {
            let i = i.index(bad.len() - 1); // keep the final delimiter
            bad[i] ^= 1 << bit;
        }
        let mut d = Decoder::new();
        for f in decode::<HostMessage>(&mut d, &bad).into_iter().flatten() {
            prop_assert_eq!(&bad, &wire, "a damaged frame decoded to {:?}", f);
            prop_assert_eq!(&f.message, &message);
        }
        // Recovery: the same decoder takes the next clean frame.
        let got = decode::<HostMessage>(&mut d, &[&[0u8][..], &wire].concat());
        prop_assert_eq!(got.len(), 1);
        prop_assert_eq!(got[0].as_ref().map(|f| &f.message), Ok(&message));
    }

    /// Frames cut short, spliced into each other, or buried in noise never
    /// give a message that was not sent whole.
    #[test]
    fn cut_and_spliced_frames_are_rejected(
        a in host_frame(),
        b in host_frame(),
        cut in any::<prop::sample::Index>(),
        noise in prop::collection::vec(1u8..=255, 0..300),
    ) {
        let (wa, ma) = a;
        let (wb, mb) = b;
        let k = cut.index(wa.len() - 1);
        let mut line = wa[..k].to_vec();
        line.extend_from_slice(&noise);
        line.extend_from_slice(&wb);
        line.extend_from_slice(&wa);
        let mut d = Decoder::new();
        let out: Vec<HostMessage> = decode::<HostMessage>(&mut d, &line)
            .into_iter()
            .filter_map(Result::ok)
            .map(|f| f.message)
            .collect();
        // Everything before `wb`'s delimiter is one frame: `wb` itself only
        // when nothing came before it, else junk that never decodes. The
        // whole frame after it always does.
        if k == 0 && noise.is_empty() {
            prop_assert_eq!(out, vec![mb, ma]);
        } else {
            prop_assert_eq!(out, vec![ma]);
        }
    }
}
