//! Recording cost of a typical run: 10 s logged every 10 ms (1,001 samples), 20 plot series,
//! the engine's 4 bodies and 3 ghosts, to an `.rrd` file (including closing and renaming it).

use bikecheck::record::{self, demo, RecordSettings};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench_record(c: &mut Criterion) {
    let trace = demo::circle_run(10.0, 0.01, &["huang", "astrom", "whipple"]);
    assert_eq!(trace.time.len(), 1001);
    let dir = std::env::temp_dir().join(format!("bikecheck-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("bench.rrd");
    let settings = RecordSettings::file(&path);
    let s = record::record(&trace, &settings).expect("record");
    eprintln!(
        "1,001 samples, {} plot series, {} ghosts: {} bytes",
        s.plot_series,
        s.ghosts,
        s.file_bytes.unwrap_or(0)
    );
    c.bench_function("record 10 s @ 10 ms to file", |b| {
        b.iter(|| record::record(&trace, &settings).expect("record"))
    });
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench_record
}
criterion_main!(benches);
