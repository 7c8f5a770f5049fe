//! The main job's cost split: `bikecheck run` of the default scene (the default engine, 10 s
//! of 1 ms steps of 16 rapier steps each; five analytic models; comparison) against recording
//! its trace to an `.rrd` file.
//! The ratio of the two is the recording overhead the README quotes.

use bikecheck::record::{self, RecordSettings};
use bikecheck::report;
use bikecheck::run::{self, RunOptions};
use bikecheck::scene::LoadedScene;
use criterion::{criterion_group, criterion_main, Criterion};

fn bench_run(c: &mut Criterion) {
    let scene = LoadedScene::embedded("huang_balance")
        .expect("embedded")
        .expect("valid");
    let opts = RunOptions::default();
    let out = run::run(&scene, &opts).expect("run");
    let trace = report::to_trace(&out);
    let dir = std::env::temp_dir().join(format!("bikecheck-bench-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let settings = RecordSettings::file(dir.join("bench.rrd"));
    let mut g = c.benchmark_group("default scene");
    g.sample_size(10);
    g.bench_function("run (engine + models + comparison)", |b| {
        b.iter(|| run::run(&scene, &opts).expect("run"))
    });
    g.bench_function("trace only (to_trace)", |b| {
        b.iter(|| report::to_trace(&out))
    });
    g.bench_function("trace + record to .rrd", |b| {
        b.iter(|| record::record(&report::to_trace(&out), &settings).expect("record"))
    });
    g.finish();
    drop(trace);
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench_run);
criterion_main!(benches);
