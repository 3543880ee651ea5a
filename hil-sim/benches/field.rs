//! Cost of one field evaluation of the default rig, per model: the exact
//! model runs once per robot point per simulator tick, so it sets how many
//! points a 10 kHz scene can afford.

// `criterion_group!` generates an undocumented `pub fn`.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use helmsman_sim::coil::{AxisPlant, FieldModel, Rig};

fn field(c: &mut Criterion) {
    let rig = Rig::default();
    let currents = [10.0, -5.0, 3.0];
    // Off every axis, so no branch of the loop field is skipped.
    let p = [0.043, -0.021, 0.011];
    c.bench_function("field exact", |b| {
        b.iter(|| rig.field_t(black_box(currents), black_box(p), FieldModel::Exact))
    });
    c.bench_function("field uniform", |b| {
        b.iter(|| rig.field_t(black_box(currents), black_box(p), FieldModel::Uniform))
    });
    let mut plant = AxisPlant::new(1.2, 0.065, 60.0);
    c.bench_function("plant step", |b| {
        b.iter(|| plant.step(black_box(24.0), black_box(1e-4)))
    });
}

criterion_group!(benches, field);
criterion_main!(benches);
