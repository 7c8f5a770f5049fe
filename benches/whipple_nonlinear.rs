//! Cost of the nonlinear Whipple model beside the engine, measured side by side in one run:
//! one right-hand-side evaluation (the equations of motion at a general state), a 10 s free
//! run of the benchmark bicycle sampled every 1 ms at the default tolerance (1e-10), and the
//! default engine's 10 s run at 1 ms from the same start. The run prints its
//! evaluations per run, so the cost per evaluation can be read off too.

use bikecheck::analytic::whipple_nonlinear::simulate::{self, Initial};
use bikecheck::analytic::whipple_nonlinear::{
    Configuration, Drive, Inputs, NonlinearWhipple, RearDrive, SteerDrive,
};
use bikecheck::bicycle::presets;
use bikecheck::engine::{Engine, EngineSettings, InitialState};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let b = presets::benchmark();
    let model = NonlinearWhipple::from_bicycle(&b).expect("model");
    let lam = model.steer_axis_tilt;
    // A general state (Basu-Mandal 2007 Table 1's roll and steer, all rates non-zero).
    let (roll, steer) = (0.6206670416476966, -0.2311385135743);
    let q = Configuration {
        yaw: 0.3,
        roll,
        pitch: model.pitch(roll, steer, lam).expect("pitch"),
        steer,
    };
    let ui = [-0.6068425835418, -8.912989661489, -0.4859824687093];
    let mut g = c.benchmark_group("whipple_nonlinear");
    g.bench_function(
        "one evaluation (accelerations at a general state)",
        |bench| bench.iter(|| model.evaluate(&q, std::hint::black_box(ui), &Inputs::default())),
    );
    g.bench_function("one evaluation with contact forces", |bench| {
        bench.iter(|| model.evaluate_with_forces(&q, std::hint::black_box(ui), &Inputs::default()))
    });
    g.bench_function(
        "pitch from the holonomic constraint (warm start)",
        |bench| bench.iter(|| model.pitch(std::hint::black_box(roll), steer, q.pitch + 1e-4)),
    );
    let init = Initial {
        speed: 5.0,
        roll_rate: 0.5,
        ..Default::default()
    };
    let drive = Drive {
        steer: SteerDrive::Free,
        rear: RearDrive::Free,
    };
    let run = simulate::simulate(&model, &init, drive, 0.001, 10_001).expect("run");
    eprintln!(
        "whipple_nonlinear 10 s free run (5 m/s, 0.5 rad/s kick, 10,001 samples): {} evaluations, {} steps",
        run.evaluations, run.steps
    );
    g.sample_size(20);
    g.bench_function("10 s free run sampled every 1 ms", |bench| {
        bench.iter(|| simulate::simulate(&model, &init, drive, 0.001, 10_001).expect("run"))
    });
    let settings = EngineSettings::default();
    let engine_init = InitialState {
        speed: 5.0,
        roll_rate: 0.5,
        ..Default::default()
    };
    g.sample_size(10);
    g.bench_function(
        "engine: 10 s at 1 ms (the default: 16 rapier steps each)",
        |bench| {
            bench.iter(|| {
                let mut e = Engine::new(&b, &settings, &engine_init).expect("engine");
                for _ in 0..10_000 {
                    e.step().expect("step");
                    std::hint::black_box(e.state());
                }
            })
        },
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
