//! Cost of one 3-axis sample for each sine method, and of a whole device
//! tick. Run with `cargo bench -p helmsman-firmware --bench sine`.

// `criterion_group!` defines a public function that cannot carry a doc comment.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use helmsman_firmware::sine::Method;
use helmsman_firmware::{Config, Device, Identity};
use helmsman_protocol::{frame, HostMessage, Waveform, MAX_FRAME_LEN};

fn sine_methods(c: &mut Criterion) {
    let mut g = c.benchmark_group("sine-3-axis");
    for m in Method::ALL {
        // Three phases a third of a turn apart, advanced each iteration like
        // a DDS so the branch predictor sees every quadrant.
        let mut p = [0u32, 0x5555_5555, 0xAAAA_AAAA];
        g.bench_function(m.name(), |b| {
            b.iter(|| {
                for q in p.iter_mut() {
                    *q = q.wrapping_add(0x0123_4567);
                }
                let p = black_box(p);
                [m.sin(p[0]), m.sin(p[1]), m.sin(p[2])]
            })
        });
    }
    g.finish();
}

fn device_tick(c: &mut Criterion) {
    let identity = Identity {
        firmware: "bench",
        version: "0",
        capabilities: 0,
    };
    let mut dev: Device<16> = Device::new(Config::default(), identity);
    let axes = [
        Waveform::sine(10.0, 2.0, 0.0),
        Waveform::sine(10.0, 2.0, 90.0),
        Waveform::square(5.0, 2.0, 0.0),
    ];
    let mut buf = [0u8; MAX_FRAME_LEN];
    let n = frame::encode(1, &HostMessage::SetWaveforms { axes }, &mut buf).unwrap();
    dev.receive(0, &buf[..n]);
    let mut now = 0u64;
    c.bench_function("device-tick-holding-3-axes", |b| {
        b.iter(|| {
            now += 1;
            // Keep the watchdog fed without a frame per tick: the watchdog
            // would otherwise ramp down after 5000 iterations.
            if now % 4_000 == 0 {
                dev.receive(now, &buf[..n]);
            }
            dev.tick(black_box(now), black_box([1.0, 2.0, 3.0]))
        })
    });
}

criterion_group!(benches, sine_methods, device_tick);
criterion_main!(benches);
