//! Cases per second of a sweep with 1 and 2 jobs: 8 cases of Huang's bicycle with the rider
//! (initial lean x speed, 2 s each, four models), run through the same code as `bikecheck
//! sweep` (case files included). Criterion reports the throughput in cases/s; with 2 cores
//! free, 2 jobs should give at least 1.8 times the rate of 1.

use bikecheck::sweep::exec::{self, ExecOptions};
use bikecheck::sweep::Sweep;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::time::Duration;

const SWEEP: &str = r#"
name = "bench"
scene = "huang_balance"
models = ["huang", "huang_as_published", "astrom", "whipple"]
[set]
duration = 2.0
[axis1]
key = "initial.roll"
unit = "deg"
start = 1.0
stop = 10.0
steps = 4
[axis2]
key = "initial.speed"
start = 4.0
stop = 6.0
steps = 2
"#;

fn bench_sweep(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let sweep = Sweep::parse(SWEEP, "bench.toml", dir.path()).expect("sweep");
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(12));
    g.throughput(Throughput::Elements(sweep.case_count() as u64));
    for jobs in [1, 2] {
        let opts = ExecOptions {
            out: dir.path().join(format!("jobs{jobs}")),
            jobs,
            shard: None,
            resume: false,
            progress: false,
        };
        g.bench_function(format!("8 cases, {jobs} job(s)"), |b| {
            b.iter(|| exec::execute(&sweep, &opts).expect("sweep runs"))
        });
    }
    g.finish();
}

criterion_group!(benches, bench_sweep);
criterion_main!(benches);
