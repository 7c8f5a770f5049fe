//! The engine's own error against the exact nonlinear Whipple model, as the README's section
//! "The engine's own error, against `whipple_nonlinear`" quotes it: benchmark bicycle, free
//! steer, 0.5 rad/s roll-rate kick, 10 s, relative RMS of the roll difference. The figures
//! are read from README.md (the one place they are written) and held to their printed
//! digits: the settings table, the list across speeds and the substep figures.

#[path = "support/readme.rs"]
mod readme;

use bikecheck::analytic::whipple_nonlinear::simulate::{self, Initial};
use bikecheck::analytic::whipple_nonlinear::{Drive, NonlinearWhipple, RearDrive, SteerDrive};
use bikecheck::bicycle::presets;
use bikecheck::engine::{Engine, EngineSettings, InitialState, SteerInput};

const DURATION: f64 = 10.0;
const KICK: f64 = 0.5;

/// Roll error (%) of the engine with `settings` at `speed`, over the time both wheels keep
/// contact in the exact model (it stops when the bicycle lies down).
fn roll_error(speed: f64, settings: &EngineSettings) -> f64 {
    let dt = settings.dt;
    let model = NonlinearWhipple::from_bicycle(&presets::benchmark()).unwrap();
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
    let exact: Vec<f64> = simulate::simulate(&model, &init, drive, dt, n)
        .unwrap()
        .samples
        .iter()
        .map(|s| s.roll)
        .collect();
    let mut e = Engine::new(
        &presets::benchmark(),
        settings,
        &InitialState {
            speed,
            roll_rate: KICK,
            ..Default::default()
        },
    )
    .unwrap();
    e.set_steer(SteerInput::Free);
    let mut got = vec![e.state().roll];
    while got.len() < exact.len() {
        if e.step().is_err() {
            break;
        }
        got.push(e.state().roll);
    }
    let m = got.len().min(exact.len());
    let d: f64 = (0..m).map(|k| (got[k] - exact[k]).powi(2)).sum();
    let r: f64 = exact[..m].iter().map(|x| x * x).sum();
    100.0 * (d / r).sqrt()
}

#[test]
fn the_engines_own_error_across_speeds_and_settings_is_as_the_readme_says() {
    let text = readme::text();
    let default = EngineSettings::default();
    // "Across speeds (1 ms x 4 substeps, rapier's contact): 0.23 % at 7 m/s, ..."
    let q = readme::after(
        &text,
        "Across speeds (1 ms x 4 substeps, rapier's contact):",
        12,
    );
    for k in 0..6 {
        let speed = q[2 * k + 1].value;
        let err = roll_error(speed, &default);
        eprintln!("{speed} m/s: {err:.3} %");
        q[2 * k].check(&format!("the engine's roll error at {speed} m/s (%)"), err);
    }
    // "More substeps help (4 m/s: 2.5 % with 8, 1.5 % with 16)".
    let q = readme::after(&text, "More substeps help (4 m/s:", 4);
    for k in 0..2 {
        let substeps = q[2 * k + 1].value as usize;
        let err = roll_error(
            4.0,
            &EngineSettings {
                substeps,
                ..default
            },
        );
        eprintln!("4 m/s with {substeps} substeps: {err:.3} %");
        q[2 * k].check(
            &format!("the roll error at 4 m/s, {substeps} substeps (%)"),
            err,
        );
    }
    // The settings table at 5 m/s: rapier's defaults, then the two fixes in turn.
    let rows = [
        (
            "| rapier's defaults (1 stabilization iteration), tyres released on the ground |",
            1,
            false,
        ),
        (
            "| 2 stabilization iterations (bikecheck's default) |",
            2,
            false,
        ),
        (
            "| and the contacts settled at t = 0 (bikecheck's default) |",
            2,
            true,
        ),
    ];
    for (row, iterations, settle) in rows {
        let err = roll_error(
            5.0,
            &EngineSettings {
                stabilization_iterations: iterations,
                settle_contacts: settle,
                ..default
            },
        );
        eprintln!("{row} {err:.3} %");
        readme::figure(&text, row).check("the settings table's roll error at 5 m/s (%)", err);
    }
}
