//! Arbitrary bytes into the frame decoder, both message directions: no
//! panic, at most one result per delimiter, an error names a sequence
//! number only for an intact frame, every decoded message fits a frame
//! again, and the decoder takes a clean frame afterwards.
#![no_main]

use helmsman_protocol::frame::{self, Decoder, FrameError};
use helmsman_protocol::{DeviceMessage, Frame, HostMessage, MAX_FRAME_LEN};
use libfuzzer_sys::fuzz_target;
use serde::Serialize;

/// Checks one decoder result.
fn check<M: Serialize>(r: &Result<Frame<M>, FrameError>) {
    let mut wire = [0u8; MAX_FRAME_LEN];
    match r {
        Ok(f) => {
            assert!(frame::encode(f.seq, &f.message, &mut wire).is_ok());
        }
        Err(e) => {
            let intact = matches!(
                e,
                FrameError::VersionMismatch { .. }
                    | FrameError::UnknownMessage { .. }
                    | FrameError::MalformedMessage { .. }
            );
            assert_eq!(e.seq().is_some(), intact, "{e:?}");
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let delimiters = data.iter().filter(|&&b| b == 0).count();
    let mut host = Decoder::new();
    let mut dev = Decoder::new();
    let (mut h, mut d) = (0, 0);
    for &b in data {
        if let Some(r) = host.push::<HostMessage>(b) {
            check(&r);
            h += 1;
        }
        if let Some(r) = dev.push::<DeviceMessage>(b) {
            check(&r);
            d += 1;
        }
    }
    assert!(h <= delimiters && d <= delimiters);
    let mut wire = [0u8; MAX_FRAME_LEN + 1];
    let n = frame::encode(7, &HostMessage::Ping, &mut wire[1..]).unwrap();
    let got: Vec<_> = wire[..n + 1]
        .iter()
        .filter_map(|&b| host.push::<HostMessage>(b))
        .collect();
    // The leading delimiter ends whatever partial frame the input left
    // (one result at most: a rejection, or a message if those bytes were a
    // whole frame that only lacked its delimiter), then the clean frame
    // decodes.
    assert!(got.len() == 1 || got.len() == 2);
    let last = got.last().expect("a result");
    assert_eq!(last.as_ref().map(|f| &f.message), Ok(&HostMessage::Ping));
});
