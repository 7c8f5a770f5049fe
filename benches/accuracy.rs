//! Accuracy against cost of the engine, beside MuJoCo's, in one run: the benchmark bicycle
//! after a 0.5 rad/s roll-rate kick, free steer, 10 s, at 4 and 5 m/s; the roll error is the
//! RMS difference over the RMS of the exact nonlinear Whipple model (`whipple_nonlinear`) and
//! the cost is CPU seconds per simulated second (bikecheck: the engine's steps and state
//! read-out; MuJoCo: its own stepping and sampling as `trace.py` reports it).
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
use std::time::Instant;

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

/// bikecheck's engine at (dt, substeps): (CPU s per simulated s, roll error %).
fn engine(speed: f64, dt: f64, substeps: usize, exact: &[f64]) -> (f64, f64) {
    let b = presets::benchmark();
    let s = EngineSettings {
        dt,
        substeps,
        ..Default::default()
    };
    let init = InitialState {
        speed,
        roll_rate: KICK,
        ..Default::default()
    };
    let n = (DURATION / dt).round() as usize;
    let start = Instant::now();
    let mut e = Engine::new(&b, &s, &init).expect("engine");
    let mut roll = Vec::with_capacity(n + 1);
    roll.push(e.state().roll);
    for _ in 0..n {
        e.step().expect("step");
        roll.push(e.state().roll);
    }
    let cpu = start.elapsed().as_secs_f64();
    (cpu / DURATION, 100.0 * relative_rms(&roll, exact))
}

/// MuJoCo at `dt` through the peer's trace.py: (CPU s per simulated s, roll error %), or why
/// not.
fn mujoco(python: &str, speed: f64, dt: f64) -> Result<(f64, f64), String> {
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
    let exact = exact_roll(speed, 0.01);
    let got: Vec<f64> = rows.iter().map(|r| r.1).collect();
    Ok((cpu / DURATION, 100.0 * relative_rms(&got, &exact)))
}

fn main() {
    // `cargo bench` passes `--bench`; any other argument filters nothing here.
    let python = std::env::var("BIKECHECK_PYTHON").unwrap_or_else(|_| "python3".into());
    let has_mujoco = Command::new(&python)
        .args(["-c", "import mujoco"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    let mut points = Vec::new();
    println!("engine     config          speed  CPU s per s  roll error");
    for speed in [4.0, 5.0] {
        let mut exact_at = std::collections::BTreeMap::new();
        for (dt, sub) in [
            (0.004, 8),
            (0.002, 4),
            (0.001, 1),
            (0.001, 4),
            (0.001, 8),
            (0.0005, 8),
        ] {
            let key = (dt * 1e7) as u64;
            let exact = exact_at.entry(key).or_insert_with(|| exact_roll(speed, dt));
            let (cpu, err) = engine(speed, dt, sub, exact);
            let label = format!("{} ms x {sub}", dt * 1e3);
            println!("bikecheck  {label:<14}  {speed:>4} m/s  {cpu:>10.4}  {err:>8.2} %");
            points.push((
                speed,
                CostPoint {
                    engine: format!("bikecheck {speed} m/s"),
                    label,
                    cpu_per_second: cpu,
                    error_percent: err,
                },
            ));
        }
        if has_mujoco {
            for dt in [0.002, 0.001, 0.0005, 0.00025] {
                match mujoco(&python, speed, dt) {
                    Ok((cpu, err)) => {
                        let label = format!("{} ms", dt * 1e3);
                        println!(
                            "MuJoCo     {label:<14}  {speed:>4} m/s  {cpu:>10.4}  {err:>8.2} %"
                        );
                        points.push((
                            speed,
                            CostPoint {
                                engine: format!("MuJoCo {speed} m/s"),
                                label,
                                cpu_per_second: cpu,
                                error_percent: err,
                            },
                        ));
                    }
                    Err(e) => println!("MuJoCo     {dt} s: not run ({e})"),
                }
            }
        } else {
            println!("MuJoCo: not run (`{python} -c 'import mujoco'` fails; pip install mujoco, or set BIKECHECK_PYTHON)");
        }
    }
    let path = std::env::var("BIKECHECK_ACCURACY_PNG")
        .map(PathBuf::from)
        .unwrap_or_else(|_| {
            PathBuf::from(std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| "target".into()))
                .join("accuracy.png")
        });
    let pts: Vec<CostPoint> = points.into_iter().map(|(_, p)| p).collect();
    match accuracy_cost(
        &pts,
        "Engine accuracy against cost: benchmark bicycle, 0.5 rad/s kick, 10 s",
        &path,
    ) {
        Ok(()) => println!("wrote {}", path.display()),
        Err(e) => println!("no picture: {e}"),
    }
}
