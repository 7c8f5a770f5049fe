//! Eigenvalue sweep of the linearised Whipple bicycle: 10,001 speeds (0..10 m/s) with the
//! fast closed-form quartic method (target <= 5 ms), against nalgebra's Schur method, and
//! the weave / capsize speed searches.

use bikecheck::analytic::whipple::WhippleModel;
use bikecheck::bicycle::presets;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn eigen(c: &mut Criterion) {
    let model = WhippleModel::from_bicycle(&presets::benchmark()).expect("benchmark model");
    let speeds: Vec<f64> = (0..=10_000).map(|k| k as f64 * 1e-3).collect();
    c.bench_function("eigen_sweep fast 10001 speeds", |b| {
        b.iter(|| black_box(model.eigen_sweep(black_box(&speeds))))
    });
    c.bench_function("eigen_sweep nalgebra 10001 speeds", |b| {
        b.iter(|| {
            black_box(
                speeds
                    .iter()
                    .map(|&v| model.eigenvalues_nalgebra(v))
                    .collect::<Vec<_>>(),
            )
        })
    });
    c.bench_function("weave_speed", |b| b.iter(|| black_box(model.weave_speed())));
    c.bench_function("capsize_speed", |b| {
        b.iter(|| black_box(model.capsize_speed()))
    });
}

criterion_group!(benches, eigen);
criterion_main!(benches);
