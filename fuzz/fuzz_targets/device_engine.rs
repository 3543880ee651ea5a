//! Arbitrary bytes into the device core, cut into chunks with ticks in
//! between: no panic, every setpoint finite and within its axis limit.
#![no_main]

use helmsman_firmware::{Config, Device, Identity};
use helmsman_protocol::MAX_FRAME_LEN;
use libfuzzer_sys::fuzz_target;

const IDENTITY: Identity = Identity {
    firmware: "helmsman-fuzz",
    version: "0.1.0",
    capabilities: 0,
};

fuzz_target!(|data: &[u8]| {
    let cfg = Config {
        tick_hz: 1000,
        ..Config::default()
    };
    let limits = cfg.limits_mt;
    let mut dev: Device<4> = Device::new(cfg, IDENTITY);
    let mut now = 0;
    let mut measured = [0f32; 3];
    let mut wire = [0u8; MAX_FRAME_LEN];
    // The first byte of each chunk says how many ticks follow it.
    for chunk in data.chunks(64) {
        dev.receive(now, &chunk[1..]);
        for _ in 0..chunk[0] {
            now += 1;
            let out = dev.tick(now, measured);
            for (b, l) in out.setpoint_mt.iter().zip(limits) {
                assert!(b.is_finite() && b.abs() <= l + 1e-4);
            }
            measured = out.current_ref_a;
        }
        while dev.pop_tx(&mut wire).is_some() {}
    }
});
