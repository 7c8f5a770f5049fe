//! Accuracy against cost of the engine, beside MuJoCo's, in one run: the benchmark bicycle
//! after a 0.5 rad/s roll-rate kick, free steer, 10 s, at 3.5, 4, 4.5, 5, 6 and 7 m/s; the
//! roll error is the RMS difference over the RMS of the exact nonlinear Whipple model
//! (`whipple_nonlinear`), each setting's worst over the speeds, and the cost is CPU seconds
//! per simulated second, the mean over the speeds (bikecheck: this thread's CPU time for the
//! engine's steps and state read-out; MuJoCo: its own stepping and sampling as `trace.py`
//! reports it, with its contact time constant tau at twice its step).
//!
//! `cargo bench --bench accuracy` prints the table and writes `accuracy.png` into the target
//! folder (or `$BIKECHECK_ACCURACY_PNG`). MuJoCo is run through
//! `../shared/peers/mujoco_bike/trace.py` with `$BIKECHECK_PYTHON` (default `python3`) when
//! that Python can import mujoco; otherwise its rows are left out with a message.

use bikecheck::analytic::whipple_nonlinear::simulate::{self, Initial};
use bikecheck::analytic::whipple_nonlinear::{Drive, NonlinearWhipple, RearDrive, SteerDrive};
use bikecheck::bicycle::presets;
use bikecheck::engine::{Engine, EngineSettings, InitialState};
use bikecheck::plot::{accuracy_cost, CostPoint};
use std::path::PathBuf;
use std::process::Command;

const DURATION: f64 = 10.0;
const KICK: f64 = 0.5;

/// The exact roll every `dt` from 0 to DURATION.
fn exact_roll(speed: f64, dt: f64) -> Vec<f64> {
    let model = NonlinearWhipple::from_bicycle(&presets::benchmark()).expect("model");
    let init = Initial {
        speed,
        roll_rate: KICK,
        ..Default::default()
    };
    let drive = Drive {
        steer: SteerDrive::Free,
        rear: RearDrive::Free,
    };
    let n = (DURATION / dt).round() as usize + 1;
    let run = simulate::simulate(&model, &init, drive, dt, n).expect("exact run");
    run.samples.iter().map(|s| s.roll).collect()
}

fn relative_rms(got: &[f64], exact: &[f64]) -> f64 {
    let n = got.len().min(exact.len());
    let d: f64 = (0..n).map(|k| (got[k] - exact[k]).powi(2)).sum();
    let r: f64 = exact[..n].iter().map(|x| x * x).sum();
    (d / r).sqrt()
}

/// CPU time of this thread, s.
fn thread_cpu() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

/// bikecheck's engine with settings `s`: (CPU s per simulated s, roll error %).
fn engine(speed: f64, s: &EngineSettings, exact: &[f64]) -> (f64, f64) {
    let b = presets::benchmark();
    let dt = s.dt;
    let init = InitialState {
        speed,
        roll_rate: KICK,
        ..Default::default()
    };
    let n = (DURATION / dt).round() as usize;
    let start = thread_cpu();
    let mut e = Engine::new(&b, s, &init).expect("engine");
    let mut roll = Vec::with_capacity(n + 1);
    roll.push(e.state().roll);
    for _ in 0..n {
        e.step().expect("step");
        roll.push(e.state().roll);
    }
    let cpu = thread_cpu() - start;
    (cpu / DURATION, 100.0 * relative_rms(&roll, exact))
}

/// MuJoCo at step `dt` and contact time constant `tau` through the peer's trace.py: (CPU s
/// per simulated s, roll error %), or why not.
fn mujoco(
    python: &str,
    speed: f64,
    dt: f64,
    tau: f64,
    exact: &[f64],
) -> Result<(f64, f64), String> {
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/peers/mujoco_bike/trace.py");
    if !script.exists() {
        return Err(format!("{} not found", script.display()));
    }
    let out = Command::new(python)
        .arg(&script)
        .args([
            "--speed",
            &speed.to_string(),
            "--roll-rate",
            &KICK.to_string(),
        ])
        .args(["--duration", &DURATION.to_string(), "--dt", &dt.to_string()])
        .args(["--tau", &tau.to_string()])
        .output()
        .map_err(|e| format!("{python}: {e}"))?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr)
            .lines()
            .last()
            .unwrap_or("")
            .into());
    }
    let err = String::from_utf8_lossy(&out.stderr);
    // "mujoco 4.1.0: dt 0.001 s, 10000 steps, 0.1581 CPU s (15.81 us/step incl. sampling)"
    let cpu: f64 = err
        .split(", ")
        .find(|p| p.contains(" CPU s"))
        .and_then(|p| p.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| format!("no CPU figure in trace.py's stderr: {err}"))?;
    // Rows every 10 ms: t, phi, ...
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let mut f = l.split(',').map(|x| x.parse::<f64>());
            Some((f.next()?.ok()?, f.next()?.ok()?))
        })
        .collect();
    let got: Vec<f64> = rows.iter().map(|r| r.1).collect();
    Ok((cpu / DURATION, 100.0 * relative_rms(&got, exact)))
}

/// The speeds of the comparison: the 3-7 m/s band above the bicycle's fall at 3 m/s
/// (the weave grows below 4.29 m/s; 3.5 m/s is the hardest case).
const SPEEDS: [f64; 6] = [3.5, 4.0, 4.5, 5.0, 6.0, 7.0];

/// One configuration's worst roll error over [`SPEEDS`] (%) and mean cost (CPU s per s).
struct Row {
    engine: &'static str,
    label: String,
    errors: Vec<f64>,
    cpu: f64,
}

impl Row {
    fn worst(&self) -> f64 {
        self.errors.iter().copied().fold(0.0, f64::max)
    }
    fn print(&self) {
        let errs: Vec<String> = self.errors.iter().map(|e| format!("{e:6.2}")).collect();
        println!(
            "{:<9}  {:<30}  {:>9.4}  {:>8.2} %   {}",
            self.engine,
            self.label,
            self.cpu,
            self.worst(),
            errs.join(" ")
        );
    }
}

fn main() {
    // `cargo bench` passes `--bench`; any other argument filters nothing here.
    let python = std::env::var("BIKECHECK_PYTHON").unwrap_or_else(|_| "python3".into());
    let has_mujoco = Command::new(&python)
        .args(["-c", "import mujoco"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    let speeds: Vec<String> = SPEEDS.iter().map(|v| format!("{v:>6}")).collect();
    println!(
        "engine     setting                         CPU s/s   worst error  at m/s: {}",
        speeds.join(" ")
    );
    let exact: Vec<Vec<f64>> = SPEEDS.iter().map(|v| exact_roll(*v, 0.001)).collect();
    let exact_10ms: Vec<Vec<f64>> = SPEEDS.iter().map(|v| exact_roll(*v, 0.01)).collect();
    let fast = EngineSettings::fast();
    let default = EngineSettings::default();
    let mut configs: Vec<(String, EngineSettings)> = vec![
        ("1 ms x 4 substeps, rapier contact (fast)".into(), fast),
        (
            "1 ms x 16 substeps, rapier contact".into(),
            EngineSettings {
                substeps: 16,
                ..fast
            },
        ),
    ];
    for n in [4, 8, 16, 32] {
        let tag = if n == default.rapier_steps {
            " (default)"
        } else {
            ""
        };
        configs.push((
            format!("{n} rapier steps, step-tied{tag}"),
            EngineSettings {
                rapier_steps: n,
                ..default
            },
        ));
    }
    let mut rows = Vec::new();
    for (label, s) in configs {
        let mut errors = Vec::new();
        let mut cpu = 0.0;
        for (k, speed) in SPEEDS.iter().enumerate() {
            let (c, e) = engine(*speed, &s, &exact[k]);
            errors.push(e);
            cpu += c / SPEEDS.len() as f64;
        }
        let row = Row {
            engine: "bikecheck",
            label,
            errors,
            cpu,
        };
        row.print();
        rows.push(row);
    }
    if has_mujoco {
        for (dt, tau) in [
            (0.002, 0.004),
            (0.001, 0.002),
            (0.0005, 0.001),
            (0.00025, 0.0005),
            (0.0001, 0.0002),
            (0.00005, 0.0001),
        ] {
            let mut errors = Vec::new();
            let mut cpu = 0.0;
            let mut failed = None;
            for (k, speed) in SPEEDS.iter().enumerate() {
                match mujoco(&python, *speed, dt, tau, &exact_10ms[k]) {
                    Ok((c, e)) => {
                        errors.push(e);
                        cpu += c / SPEEDS.len() as f64;
                    }
                    Err(e) => failed = Some(e),
                }
            }
            if let Some(e) = failed {
                println!("MuJoCo     dt {dt} s: not run ({e})");
                continue;
            }
            let row = Row {
                engine: "MuJoCo",
                label: format!("dt {} ms, tau {} ms", dt * 1e3, tau * 1e3),
                errors,
                cpu,
            };
            row.print();
            rows.push(row);
        }
    } else {
        println!("MuJoCo: not run (`{python} -c 'import mujoco'` fails; pip install mujoco, or set BIKECHECK_PYTHON)");
    }
    let path = std::env::var("BIKECHECK_ACCURACY_PNG")
        .map(PathBuf::from)
        .unwrap_or_else(|_| {
            PathBuf::from(std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| "target".into()))
                .join("accuracy.png")
        });
    let pts: Vec<CostPoint> = rows
        .iter()
        .map(|r| CostPoint {
            engine: r.engine.to_string(),
            label: r.label.clone(),
            cpu_per_second: r.cpu,
            error_percent: r.worst(),
        })
        .collect();
    match accuracy_cost(
        &pts,
        "Engine accuracy against cost: benchmark bicycle, 0.5 rad/s kick, 10 s, worst of 3.5-7 m/s",
        &path,
    ) {
        Ok(()) => println!("wrote {}", path.display()),
        Err(e) => println!("no picture: {e}"),
    }
}
