//! Evidence for issue 13, items 13-16: hostile input is refused or warned about with a message
//! that names the file, line and field, says what is allowed, and is short; nothing aborts.
//!
//! Each test compares against something independent of the code under test: the arithmetic of
//! the range itself (every speed at most STOP, each one step apart), the value written in the
//! input, the line it was written on, or the published parameter sets (which must pass).

use bikecheck::bicycle::{params_file, presets, Bicycle, PARAMETER_KEYS};
use bikecheck::engine::{Engine, EngineSettings, InitialState};
use bikecheck::range::parse_speed_range;
use bikecheck::run::{self, RunOptions};
use bikecheck::scene::{self, LoadedScene};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bikecheck"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A short scene on the benchmark bicycle: `overrides` (TOML lines under
/// `[bicycle.overrides]`) and `extra` (more TOML, appended) as given.
fn scene_text(overrides: &str, extra: &str) -> String {
    format!(
        "name = \"hostile\"\nduration = 0.02\ndt = 0.001\n[bicycle]\npreset = \"benchmark\"\n\
         [bicycle.overrides]\n{overrides}\n[initial]\nspeed = 5.0\nroll_rate = 0.05\n{extra}"
    )
}

fn write(dir: &Path, name: &str, contents: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, contents).unwrap();
    p
}

/// 1-based line of the first line of `text` that starts with `prefix`.
fn line_of(text: &str, prefix: &str) -> usize {
    text.lines()
        .position(|l| l.trim_start().starts_with(prefix))
        .expect("prefix in text")
        + 1
}

// ---------------------------------------------------------------------------------------
// Item 14: the range parser.

/// Every range's speeds are START + k STEP, never past STOP, and none is missing: the gap from
/// the last one to STOP is under a step. Checked on the probe's range and on ranges whose
/// STOP is a rounding away from a grid point.
#[test]
fn speed_ranges_never_pass_stop_and_miss_nothing() {
    let ranges = [
        "1e-9:15:1",
        "0:10:0.01",
        "0:0.3:0.1",
        "0.1:0.7:0.1",
        "2:8:0.25",
        "1e-3:1:1e-3",
        "3:3:1",
        "0.7:9.1:0.7",
        "1e-9:1e-8:1e-9",
    ];
    for r in ranges {
        let v = parse_speed_range(r, 0.0, 10_000_000, "0:10:0.01").unwrap();
        let p: Vec<f64> = r.split(':').map(|x| x.parse().unwrap()).collect();
        let (a, b, h) = (p[0], p[1], p[2]);
        assert_eq!(v[0], a, "{r}: starts at START");
        let last = *v.last().unwrap();
        assert!(last <= b, "{r}: last speed {last:?} is past STOP {b:?}");
        assert!(
            b - last < h * (1.0 - 1e-6),
            "{r}: {last} leaves a speed out before {b}"
        );
        for (k, w) in v.windows(2).enumerate() {
            let gap = w[1] - w[0];
            assert!(gap > 0.0, "{r}: speeds {} and {} repeat", w[0], w[1]);
            // Each speed is START + k STEP (the last may be pulled back onto STOP).
            if k + 2 < v.len() {
                assert!(
                    (gap - h).abs() <= 1e-9 * h + 4.0 * f64::EPSILON * b,
                    "{r}: gap {gap}"
                );
            }
        }
    }
    let v = parse_speed_range("1e-9:15:1", 0.0, 100, "x").unwrap();
    assert_eq!(
        *v.last().unwrap(),
        15.0,
        "a speed within rounding of STOP is STOP itself"
    );
}

/// A step below the floating-point resolution of the range gives repeated speeds: refused,
/// saying why, instead of 5 speeds of which only 2 differ.
#[test]
fn a_step_below_the_floating_point_resolution_is_refused() {
    let e = parse_speed_range("1e16:1.0000000000000002e16:0.5", 0.0, 100, "x").unwrap_err();
    assert!(e.contains("resolution"), "{e}");
    assert!(e.contains("0.5"), "names the step: {e}");
    // A step that the range resolves is fine, however small against 1.
    assert_eq!(
        parse_speed_range("1:1.000001:1e-7", 0.0, 100, "x")
            .unwrap()
            .len(),
        11
    );
}

// ---------------------------------------------------------------------------------------
// Item 14: a negative uncertainty in a parameter file.

#[test]
fn a_negative_uncertainty_is_refused_naming_the_line() {
    let good = params_file::to_text(&presets::benchmark());
    let bad = good.replace("w = 1.02+/-0.0", "w = 1.02+/--10.0102");
    assert_ne!(good, bad);
    let line = line_of(&bad, "w =");
    match params_file::parse(&bad, "NegBenchmark.txt") {
        Err(params_file::ParamsFileError::Line {
            line: l, message, ..
        }) => {
            assert_eq!(l, line, "{message}");
            assert!(
                message.contains("-10.0102") && message.contains(">= 0"),
                "{message}"
            );
        }
        other => panic!("a negative uncertainty was accepted: {other:?}"),
    }
    // The YAML form reads values through the same rule.
    let yaml = "parameterization: benchmark\nvalues:\n".to_string()
        + &PARAMETER_KEYS
            .iter()
            .map(|k| {
                let v = presets::benchmark().get(k).unwrap();
                if *k == "mB" {
                    format!("  {k}: {v}+/--1\n")
                } else {
                    format!("  {k}: {v}\n")
                }
            })
            .collect::<String>();
    let line = line_of(&yaml, "mB:");
    match params_file::parse_yaml(&yaml, "benchmark-neg.yml") {
        Err(params_file::ParamsFileError::Line { line: l, .. }) => assert_eq!(l, line),
        other => panic!("a negative uncertainty was accepted: {other:?}"),
    }
}

// ---------------------------------------------------------------------------------------
// Item 13: messages that mislead.

/// `--dt 1e-300` is the step's fault, not the duration's, and the message is short.
#[test]
fn a_tiny_step_blames_dt_in_a_short_message() {
    let loaded = LoadedScene::embedded("benchmark_stable_5ms")
        .unwrap()
        .unwrap();
    let opts = |dt: Option<f64>, duration: Option<f64>| RunOptions {
        dt,
        duration,
        analytic_only: true,
        progress: false,
        outputs: false,
    };
    let e = run::run(&loaded, &opts(Some(1e-300), None))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("--dt 1e-300"), "{e}");
    assert!(e.len() < 200, "{} characters: {e}", e.len());
    let e = run::run(&loaded, &opts(None, Some(1e300)))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("--duration 1e300"), "{e}");
    assert!(e.len() < 200, "{} characters: {e}", e.len());
    // The binary says the same.
    let o = bin()
        .args(["run", "benchmark_stable_5ms", "--no-rrd", "--dt", "1e-300"])
        .output()
        .unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("error: --dt 1e-300") && err.len() < 200,
        "{err}"
    );
}

/// Extreme values in a scene file are printed in exponent form, not as 300 digits.
#[test]
fn extreme_scene_values_are_printed_short() {
    for (key, line) in [
        ("duration", "duration = 1e300"),
        ("dt", "dt = 1e-300"),
        ("initial.speed", "speed = 1e300"),
    ] {
        let t = scene_text("", "")
            .replace(
                "duration = 0.02",
                if key == "duration" {
                    line
                } else {
                    "duration = 0.02"
                },
            )
            .replace("dt = 0.001", if key == "dt" { line } else { "dt = 0.001" })
            .replace(
                "speed = 5.0",
                if key == "initial.speed" {
                    line
                } else {
                    "speed = 5.0"
                },
            );
        let e = scene::parse(&t, "x.toml", Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(e.contains(&format!("'{key}'")), "{e}");
        assert!(e.len() < 200, "{} characters: {e}", e.len());
    }
}

fn engine_error(b: &Bicycle, init: &InitialState, steps: usize) -> String {
    match Engine::new(b, &EngineSettings::default(), init) {
        Err(e) => e.to_string(),
        Ok(mut e) => {
            for _ in 0..steps {
                if let Err(err) = e.step() {
                    return err.to_string();
                }
            }
            panic!("the engine ran {steps} steps")
        }
    }
}

/// A finite but absurd value is not called non-finite: the message names the quantity that
/// left the engine's range, its value, and the input that likely caused it.
#[test]
fn engine_divergence_names_the_quantity_and_the_likely_cause() {
    let kick = InitialState {
        speed: 5.0,
        roll_rate: 0.05,
        ..Default::default()
    };
    let mut tiny_wheel = presets::benchmark();
    tiny_wheel.rear_wheel.radius = 1e-300;
    let e = engine_error(&tiny_wheel, &kick, 10);
    assert!(!e.contains("non-finite"), "nothing here is non-finite: {e}");
    assert!(e.contains("rear wheel") && e.contains("rR = 1e-300"), "{e}");
    assert!(e.len() < 300, "{} characters: {e}", e.len());

    let fast_roll = InitialState {
        roll_rate: 1e6,
        ..kick
    };
    let e = engine_error(&presets::benchmark(), &fast_roll, 10);
    assert!(!e.contains("non-finite"), "{e}");
    assert!(e.contains("roll_rate = 1e6"), "{e}");
    assert!(e.len() < 300, "{} characters: {e}", e.len());

    let mut heavy = presets::benchmark();
    heavy.gravity = 1e12;
    let e = engine_error(&heavy, &kick, 100);
    assert!(e.contains("g = 1e12"), "{e}");
    assert!(!e.contains("EngineState"), "no state dump: {e}");
    assert!(e.len() < 300, "{} characters: {e}", e.len());
}

/// A bicycle the engine cannot simulate is refused with the scene file, the line of the
/// parameter and its name, before any model runs.
#[test]
fn an_engine_refusal_names_the_scene_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let t = scene_text("mB = 0.0", "");
    let path = write(dir.path(), "massless.toml", &t);
    let shown = path.display().to_string();
    let loaded = LoadedScene::load(&shown).unwrap();
    let e = run::run(&loaded, &RunOptions::default())
        .unwrap_err()
        .to_string();
    let line = line_of(&t, "mB =");
    assert!(e.contains(&format!("{shown}:{line}:")), "{e}");
    assert!(e.contains("mB"), "{e}");
    // The analytic models alone can use it.
    let opts = RunOptions {
        analytic_only: true,
        ..Default::default()
    };
    assert!(run::run(&loaded, &opts).is_ok());
}

// ---------------------------------------------------------------------------------------
// Item 15: bounded input.

/// An input file larger than the limit is refused naming the file and the limit, without
/// reading it (a sparse file: no disk is used), for each kind of input file.
#[test]
fn oversized_input_files_are_refused_naming_the_file_and_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let huge = |name: &str| {
        let p = d.join(name);
        std::fs::File::create(&p)
            .unwrap()
            .set_len(100 << 20)
            .unwrap();
        p
    };
    let limit = "64 MiB";
    // Scene file.
    let p = huge("huge.toml");
    let e = LoadedScene::load(&p.display().to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("huge.toml") && e.contains(limit), "{e}");
    // Parameter file, alone and from a scene.
    let p = huge("HugeBenchmark.txt");
    let e = params_file::load(&p).unwrap_err().to_string();
    assert!(e.contains("HugeBenchmark.txt") && e.contains(limit), "{e}");
    let t = scene_text("", "").replace(
        "preset = \"benchmark\"\n[bicycle.overrides]\n",
        "file = \"HugeBenchmark.txt\"\n",
    );
    let e = scene::parse(&t, "s.toml", d).unwrap_err().to_string();
    assert!(e.contains("HugeBenchmark.txt") && e.contains(limit), "{e}");
    // CSV steer signal.
    huge("huge.csv");
    let t = scene_text(
        "",
        "[steer]\nmode = \"prescribed\"\nsignal = { kind = \"csv\", path = \"huge.csv\" }\n",
    );
    let e = scene::parse(&t, "s.toml", d).unwrap_err().to_string();
    assert!(e.contains("huge.csv") && e.contains(limit), "{e}");
}

/// A device that never ends (`/dev/zero`) as a CSV signal, a scene or a parameter file is
/// refused at once: the process does not read until memory runs out and aborts.
#[cfg(unix)]
#[test]
fn endless_devices_are_refused_not_read() {
    let dir = tempfile::tempdir().unwrap();
    let t = scene_text(
        "",
        "[steer]\nmode = \"prescribed\"\nsignal = { kind = \"csv\", path = \"/dev/zero\" }\n",
    );
    let p = write(dir.path(), "zero.toml", &t);
    let line = line_of(&t, "signal =");
    let o = bin()
        .args(["run", p.to_str().unwrap(), "--no-rrd", "--analytic-only"])
        .output()
        .unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!(":{line}:")) && err.contains("/dev/zero"),
        "{err}"
    );
    assert!(err.contains("not a regular file"), "{err}");
    for args in [
        vec!["run", "/dev/zero", "--no-rrd"],
        vec!["eigen", "--bicycle", "/dev/zero"],
    ] {
        let o = bin().args(&args).output().unwrap();
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("/dev/zero") && err.contains("not a regular file"),
            "{args:?}: {err}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Item 16: physically impossible bicycles.

/// Run `bikecheck run` on `scene` (analytic models only, a few steps) with `extra` flags.
fn run_scene(dir: &Path, scene: &str, extra: &[&str]) -> Output {
    let p = write(dir, "s.toml", scene);
    let mut args = vec!["run", p.to_str().unwrap(), "--no-rrd", "--analytic-only"];
    args.extend_from_slice(extra);
    bin().args(&args).output().unwrap()
}

/// What no real bicycle has is warned about, naming the parameter, its line and the range
/// expected; `--strict` refuses it. The shipped presets and scenes, and the published
/// parameter sets, raise no warning.
#[test]
fn implausible_bicycles_are_warned_about_and_refused_with_strict() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: &[(&str, &str, &str)] = &[
        // (TOML line, the key the message names, a word of the range it expects)
        ("c = -1.0", "bicycle.overrides.c", "trail"),
        ("c = 5.0", "bicycle.overrides.c", "trail"),
        ("c = 100.0", "bicycle.overrides.c", "trail"),
        ("lam = 1.5", "bicycle.overrides.lam", "steer axis"),
        ("g = 1e-300", "bicycle.overrides.g", "gravit"),
        ("zB = 0.5", "bicycle.overrides.zB", "above the ground"),
        ("rR = 200.0", "bicycle.overrides.rR", "radius"),
        ("rF = 101.0", "bicycle.overrides.rF", "radius"),
    ];
    for (line_text, key, range_word) in cases {
        let t = scene_text(line_text, "");
        let line = line_of(&t, line_text);
        let o = run_scene(d, &t, &[]);
        let err = text(&o.stderr);
        let warning = err
            .lines()
            .find(|l| l.starts_with("warning:") && l.contains(key))
            .unwrap_or_else(|| panic!("{line_text}: no warning naming {key}: {err}"));
        assert!(warning.contains(&format!("s.toml:{line}:")), "{warning}");
        assert!(warning.contains(range_word), "{warning}");
        assert!(warning.len() < 400, "{warning}");
        let o = run_scene(d, &t, &["--strict"]);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{line_text} --strict: {err}");
        assert!(err.contains("error:") && err.contains(key), "{err}");
    }
    // Friction: 1e300 is implausible, 0 is impossible (no bicycle rolls on ice without
    // friction) and refused without --strict.
    let t = scene_text("", "[engine]\nfriction = 1e300\n");
    let err = text(&run_scene(d, &t, &[]).stderr);
    assert!(
        err.lines()
            .any(|l| l.starts_with("warning:") && l.contains("engine.friction")),
        "{err}"
    );
    let t = scene_text("", "[engine]\nfriction = 0.0\n");
    let o = run_scene(d, &t, &[]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("engine.friction") && err.contains("> 0"),
        "{err}"
    );

    // Nothing shipped or published warns.
    for (name, _) in scene::EMBEDDED {
        let o = bin()
            .args([
                "run",
                name,
                "--no-rrd",
                "--analytic-only",
                "--duration",
                "0.01",
                "--strict",
            ])
            .output()
            .unwrap();
        let err = text(&o.stderr);
        assert!(o.status.success(), "{name}: {err}");
        assert!(!err.contains("warning:"), "{name}: {err}");
    }
    for name in presets::PRESET_NAMES {
        let o = bin().args(["bicycle", "--bicycle", name]).output().unwrap();
        assert!(
            !text(&o.stderr).contains("warning:"),
            "{name}: {}",
            text(&o.stderr)
        );
    }
    for b in published_bicycles() {
        let p = write(
            d,
            &format!("{}Benchmark.txt", b.name),
            &params_file::to_text(&b),
        );
        let o = bin()
            .args(["bicycle", "--bicycle", p.to_str().unwrap()])
            .output()
            .unwrap();
        let err = text(&o.stderr);
        assert!(
            o.status.success() && !err.contains("warning:"),
            "{}: {err}",
            b.name
        );
    }
}

/// The parameter sets of `../shared/reference` (copied in tests/data): the benchmark's
/// Table 1 and Kooijman's two-mass-skate, read from the JSON files.
fn published_bicycles() -> Vec<Bicycle> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(f)).unwrap()).unwrap()
    };
    let mut meijaard = presets::benchmark();
    meijaard.name = "Meijaard".into();
    for v in read("meijaard2007.json")["table1_parameters"]["values"]
        .as_array()
        .unwrap()
    {
        let key = v["key"].as_str().unwrap();
        let value = match &v["value"] {
            serde_json::Value::String(s) if s == "pi/10" => std::f64::consts::PI / 10.0,
            serde_json::Value::String(_) => continue,
            other => other.as_f64().unwrap(),
        };
        meijaard.set(key, value).unwrap();
    }
    let mut tms = presets::benchmark();
    tms.name = "Tms".into();
    let o = read("other_models.json");
    let printed = o["kooijman_2011_tms"]["parameter_set"]["values_as_printed"]
        .as_object()
        .unwrap();
    assert_eq!(printed.len(), PARAMETER_KEYS.len());
    for (key, v) in printed {
        tms.set(key, v.as_str().unwrap().parse().unwrap()).unwrap();
    }
    vec![meijaard, tms]
}

/// A sweep whose axis reaches what no real bicycle has warns once, at the axis, with how many
/// cases; `--strict` refuses it before any case runs or any output is written.
#[test]
fn a_sweep_names_its_implausible_axis_and_strict_refuses_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = "name = \"tilt\"\nscene = \"huang_balance\"\nmodels = [\"astrom\"]\n[set]\nduration = 0.05\n\
                 [axis1]\nkey = \"bicycle.overrides.lam\"\nunit = \"deg\"\nstart = 0.0\nstop = 80.0\nsteps = 3\n";
    write(d, "tilt.toml", sweep);
    let line = line_of(sweep, "key = \"bicycle.overrides.lam\"");
    let run = |extra: &[&str]| {
        let mut args = vec!["sweep", "tilt.toml", "--jobs", "1", "--out", "out"];
        args.extend_from_slice(extra);
        bin().args(&args).current_dir(d).output().unwrap()
    };
    let o = run(&["--strict"]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("tilt.toml:{line}: key 'axis1.key'")),
        "{err}"
    );
    assert!(err.contains("1 of 3 cases") && err.contains("lam"), "{err}");
    assert!(!d.join("out").exists(), "--strict wrote outputs");
    let o = run(&[]);
    let err = text(&o.stderr);
    assert!(o.status.success(), "{err}");
    let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning:")).collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(
        warnings[0].contains("axis1.key") && warnings[0].contains("1 of 3 cases"),
        "{err}"
    );
}
