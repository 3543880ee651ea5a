//! Arbitrary bytes into the frame decoder, both message directions: no
//! panic, at most one result per delimiter, and the decoder takes a clean
//! frame afterwards.
#![no_main]

use helmsman_protocol::frame::{self, Decoder};
use helmsman_protocol::{DeviceMessage, HostMessage, MAX_FRAME_LEN};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let delimiters = data.iter().filter(|&&b| b == 0).count();
    let mut host = Decoder::new();
    let mut dev = Decoder::new();
    let (mut h, mut d) = (0, 0);
    for &b in data {
        h += usize::from(host.push::<HostMessage>(b).is_some());
        d += usize::from(dev.push::<DeviceMessage>(b).is_some());
    }
    assert!(h <= delimiters && d <= delimiters);
    let mut wire = [0u8; MAX_FRAME_LEN + 1];
    let n = frame::encode(7, &HostMessage::Ping, &mut wire[1..]).unwrap();
    let got: Vec<_> = wire[..n + 1]
        .iter()
        .filter_map(|&b| host.push::<HostMessage>(b))
        .collect();
    // The leading delimiter ends whatever partial frame the input left
    // (one rejected result at most), then the clean frame decodes.
    assert!(got.len() == 1 || (got.len() == 2 && got[0].is_err()));
    let last = got.last().expect("a result");
    assert_eq!(last.as_ref().map(|f| &f.message), Ok(&HostMessage::Ping));
});
