//! Steps per second of the benchmark bicycle in rapier at 1 ms with 4 substeps, one thread.

use bikecheck::bicycle::presets;
use bikecheck::engine::{Engine, EngineSettings, InitialState};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn bench_step(c: &mut Criterion) {
    let b = presets::benchmark();
    let s = EngineSettings::default();
    let init = InitialState {
        speed: 5.0,
        roll_rate: 0.05,
        ..Default::default()
    };
    let mut g = c.benchmark_group("engine");
    g.throughput(Throughput::Elements(1));
    g.bench_function("step benchmark bicycle 1 ms x4 substeps", |bench| {
        let mut e = Engine::new(&b, &s, &init).expect("engine");
        bench.iter(|| {
            // The benchmark bicycle is self-stable at 5 m/s: it rolls on indefinitely.
            e.step().expect("step");
        });
    });
    g.bench_function("step + state", |bench| {
        let mut e = Engine::new(&b, &s, &init).expect("engine");
        bench.iter(|| {
            e.step().expect("step");
            std::hint::black_box(e.state());
        });
    });
    g.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
