//! Arbitrary text into the gait-script parser: no panic, and whatever it
//! accepts passes the protocol's segment check.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(program) = helmsman_host::gait::parse_str(text, "fuzz.toml") {
            for s in &program.segments {
                assert!(s.check().is_ok());
            }
        }
    }
});
