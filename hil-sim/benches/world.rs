//! Cost of one world step of a crawling robot at the scene's own fidelity
//! (dynamic, SDIRK2, 1e-4 s), per field model, and of the friction balance
//! it solves per module per step. `hil-sim bench` gives the same costs per
//! scene as real-time factors; these isolate the step from the firmware
//! path and from the run's bookkeeping.

// `criterion_group!` generates an undocumented `pub fn`.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use helmsman_sim::coil::{FieldModel, Rig};
use helmsman_sim::robot::world::feet::{self, Contact, Friction};
use helmsman_sim::robot::world::World;

fn world_step(c: &mut Criterion) {
    let scene = helmsman_sim::scenes::load("crawl").expect("built-in scene");
    let rig = Rig::default();
    for (name, model) in [
        ("world step crawl uniform", FieldModel::Uniform),
        ("world step crawl exact", FieldModel::Exact),
    ] {
        let mut world = World::from_scene(&scene).expect("crawl builds");
        let dt = scene.dt_s;
        let mut t = 0.0f64;
        c.bench_function(name, |b| {
            b.iter(|| {
                // By and Bz at 10 mT and 2 Hz in phase, as the crawl script
                // drives them (sines instead of squares: no snap, every step
                // alike), so the feet go through stick and slip.
                let s = (std::f64::consts::TAU * 2.0 * t).sin();
                let currents = rig.currents_for_mt([0.0, 10.0 * s, 10.0 * s]);
                world
                    .step(dt, &|p| rig.field_t(currents, p, model))
                    .expect("the scene's own step");
                t += dt;
            })
        });
    }
}

fn balance(c: &mut Criterion) {
    let friction = Friction {
        mu: 0.4,
        v_slip: 5e-5,
    };
    // A lighter front row sliding while the rear holds, as in a crawl.
    let contacts = [
        Contact {
            capacity: 0.4 * 1.5e-3,
            a: 1.0,
            b: 2e-3,
        },
        Contact {
            capacity: 0.4 * 3.4e-3,
            a: 1.0,
            b: -2e-3,
        },
    ];
    c.bench_function("feet balance two rows", |b| {
        b.iter(|| feet::balance(&friction, black_box(&contacts), black_box(1e-5)))
    });
}

criterion_group!(benches, world_step, balance);
criterion_main!(benches);
