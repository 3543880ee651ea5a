//! Arbitrary bytes into the device core, cut into chunks with ticks in
//! between: no panic, every setpoint finite and within its axis limit (the
//! rig's 30/25/15 mT), every current reference and voltage finite, and
//! every frame the device sends decodes.
#![no_main]

use helmsman_firmware::{Config, Device, Identity};
use helmsman_protocol::frame::Decoder;
use helmsman_protocol::limits::FIELD_LIMIT_MT;
use helmsman_protocol::{DeviceMessage, MAX_FRAME_LEN};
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
    let mut dev: Device<4> = Device::new(cfg, IDENTITY);
    // The limits in force after sanitizing, never above the rig's.
    let limits = dev.config().limits_mt;
    for (l, rig) in limits.iter().zip(FIELD_LIMIT_MT) {
        assert!(*l <= rig);
    }
    let mut now = 0;
    let mut measured = [0f32; 3];
    let mut wire = [0u8; MAX_FRAME_LEN];
    let mut host = Decoder::new();
    // The first byte of each chunk says how many ticks follow it.
    for chunk in data.chunks(64) {
        dev.receive(now, &chunk[1..]);
        for _ in 0..chunk[0] {
            now += 1;
            let out = dev.tick(now, measured);
            for (b, l) in out.setpoint_mt.iter().zip(limits) {
                assert!(b.is_finite() && b.abs() <= l + 1e-4, "{out:?}");
            }
            assert!(out.current_ref_a.iter().all(|i| i.is_finite()), "{out:?}");
            assert!(out.voltage_v.iter().all(|v| v.is_finite()), "{out:?}");
            measured = out.current_ref_a;
        }
        while let Some(n) = dev.pop_tx(&mut wire) {
            let mut frames = 0;
            for &b in &wire[..n] {
                if let Some(r) = host.push::<DeviceMessage>(b) {
                    assert!(r.is_ok(), "the device sent {:02x?}: {r:?}", &wire[..n]);
                    frames += 1;
                }
            }
            assert_eq!(frames, 1);
        }
    }
});
