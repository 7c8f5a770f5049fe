//! Real BicycleParameters files: every file BicycleParameters reads loads here as it reads it
//! (measured inertias outside the triangle inequality warn instead of refusing, redundant keys
//! are checked, a split front frame's extra bodies and a speed are ignored, a byte-order mark
//! is dropped, comments and averaged values are read, the YAML parameter sets too), and the
//! engine's answer to a non-physical inertia. Each file is synthesized here from the
//! benchmark's Table 1 values plus the feature under test.

use bikecheck::bicycle::params_file::{self, ParamsFileError};
use bikecheck::bicycle::{presets, Bicycle, PARAMETER_KEYS};
use bikecheck::engine::{Engine, EngineError, EngineSettings, InitialState};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bikecheck"))
}

/// The benchmark's file as BicycleParameters ships it, with `edit` applied to its lines
/// (key -> replacement line, or removed with an empty replacement) and `extra` appended.
fn benchmark_file(edit: &[(&str, &str)], extra: &str) -> String {
    let b = presets::benchmark();
    let mut s = String::new();
    for key in PARAMETER_KEYS {
        match edit.iter().find(|(k, _)| *k == key) {
            Some((_, line)) if line.is_empty() => {}
            Some((_, line)) => {
                s.push_str(line);
                s.push('\n');
            }
            None => s.push_str(&format!("{key} = {:?}+/-0.0\n", b.get(key).unwrap())),
        }
    }
    s.push_str(extra);
    s
}

fn same_parameters(a: &Bicycle, b: &Bicycle) {
    for k in PARAMETER_KEYS {
        assert_eq!(a.get(k).unwrap(), b.get(k).unwrap(), "{k}");
    }
}

/// The rear frame of issue 12's bicycle: principal moments 0.481 + 0.806 < 1.316 kg m^2
/// (diagonal, so the principal moments are the file's values).
const REAR_FRAME_OUTSIDE: [(&str, &str); 4] = [
    ("IBxx", "IBxx = 0.481+/-0.003"),
    ("IByy", "IByy = 1.316+/-0.004"),
    ("IBzz", "IBzz = 0.806+/-0.003"),
    ("IBxz", "IBxz = 0.0+/-0.001"),
];

#[test]
fn a_rear_frame_outside_the_triangle_inequality_loads_with_one_warning() {
    let f = params_file::parse(&benchmark_file(&REAR_FRAME_OUTSIDE, ""), "OddBenchmark.txt")
        .expect("a measured inertia outside the triangle inequality must load");
    assert_eq!(f.warnings.len(), 1);
    let w = &f.warnings[0];
    assert_eq!(w.key, "IBxx");
    assert_eq!(w.body, "rear body");
    // By how much: 1.316 - (0.481 + 0.806) = 0.029 kg m^2, 2.2 % of the largest.
    assert!((w.shortfall() - 0.029).abs() < 1e-12, "{}", w.shortfall());
    assert!((w.relative_shortfall() - 0.029 / 1.316).abs() < 1e-12);
    let text = w.to_string();
    for want in ["IBxx", "0.4810 + 0.8060 < 1.316", "0.02900", "2.204 %"] {
        assert!(text.contains(want), "{want}: {text}");
    }
    // Nothing else changed: the other 22 parameters are the benchmark's.
    let mut want = presets::benchmark();
    for (k, v) in [
        ("IBxx", 0.481),
        ("IByy", 1.316),
        ("IBzz", 0.806),
        ("IBxz", 0.0),
    ] {
        want.set(k, v).unwrap();
    }
    want.name = "Odd".into();
    assert_eq!(f.bicycle, want);
    // The strict check (the engine's) refuses it, naming the body and the shortfall.
    let e = f.bicycle.validate().unwrap_err().to_string();
    assert!(e.contains("IBxx") && e.contains("0.02900"), "{e}");
}

#[test]
fn front_frames_outside_the_triangle_inequality_load_with_a_warning() {
    // Issue 12's front frames: 0.026 + 0.120 < 0.148 kg m^2, short by 0.002.
    let edit = [
        ("IHxx", "IHxx = 0.120"),
        ("IHyy", "IHyy = 0.148"),
        ("IHzz", "IHzz = 0.026"),
        ("IHxz", "IHxz = 0.0"),
    ];
    let f = params_file::parse(&benchmark_file(&edit, ""), "FrontBenchmark.txt").unwrap();
    assert_eq!(f.warnings.len(), 1);
    assert_eq!(f.warnings[0].key, "IHxx");
    assert!((f.warnings[0].shortfall() - 0.002).abs() < 1e-12);
    // A rotated tensor: the same principal moments with the axes turned by 0.3 rad about y
    // (I_xz != 0): the warning finds them.
    let (s, c) = (0.3f64.sin(), 0.3f64.cos());
    let (p1, p3) = (0.120, 0.026);
    let ixx = p1 * c * c + p3 * s * s;
    let izz = p1 * s * s + p3 * c * c;
    let ixz = (p1 - p3) * s * c;
    let edit = [
        ("IHxx", format!("IHxx = {ixx:?}")),
        ("IHyy", "IHyy = 0.148".into()),
        ("IHzz", format!("IHzz = {izz:?}")),
        ("IHxz", format!("IHxz = {ixz:?}")),
    ];
    let edit: Vec<(&str, &str)> = edit.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let f = params_file::parse(&benchmark_file(&edit, ""), "Rot.txt").unwrap();
    assert_eq!(f.warnings.len(), 1);
    assert!((f.warnings[0].shortfall() - 0.002).abs() < 1e-12);
}

#[test]
fn eigen_runs_such_a_bicycle_and_says_so_once() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("OddBenchmark.txt");
    std::fs::write(&path, benchmark_file(&REAR_FRAME_OUTSIDE, "")).unwrap();
    let out = bin()
        .args(["eigen", "--bicycle", path.to_str().unwrap()])
        .args(["--speeds", "4:5:0.5", "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["speeds"].as_array().unwrap().len(), 3);
    // One warning, printed once, naming the parameter and by how much.
    assert_eq!(stderr.matches("warning:").count(), 1, "{stderr}");
    assert_eq!(stderr.matches("triangle inequality").count(), 1, "{stderr}");
    assert!(
        stderr.contains("IBxx") && stderr.contains("0.02900"),
        "{stderr}"
    );
}

#[test]
fn the_engine_refuses_a_non_physical_inertia_with_the_reason() {
    let f = params_file::parse(&benchmark_file(&REAR_FRAME_OUTSIDE, ""), "Odd.txt").unwrap();
    let init = InitialState {
        speed: 5.0,
        ..Default::default()
    };
    match Engine::new(&f.bicycle, &EngineSettings::default(), &init) {
        Err(EngineError::Parameters(e)) => {
            let e = e.to_string();
            for want in [
                "IBxx",
                "triangle inequality",
                "0.02900",
                "physical rigid body",
            ] {
                assert!(e.contains(want), "{want}: {e}");
            }
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("the engine must refuse a body no rigid body can be"),
    }
    // The same bicycle inside the triangle inequality (IByy lowered to the sum) builds.
    let mut ok = f.bicycle.clone();
    ok.rear_body.iyy = 0.481 + 0.806;
    assert!(Engine::new(&ok, &EngineSettings::default(), &init).is_ok());
    // A scene with the file: the run refuses (the engine) with the reason, the analytic
    // models alone run it.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("OddBenchmark.txt"),
        benchmark_file(&REAR_FRAME_OUTSIDE, ""),
    )
    .unwrap();
    let scene = dir.path().join("odd.toml");
    std::fs::write(
        &scene,
        "name = \"odd\"\nduration = 0.5\ndt = 0.001\n[bicycle]\nfile = \"OddBenchmark.txt\"\n[initial]\nspeed = 5.0\nroll_rate = 0.05\n[steer]\nmode = \"free\"\n",
    )
    .unwrap();
    let out = bin()
        .args(["run", scene.to_str().unwrap(), "--no-rrd"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("error:") && stderr.contains("IBxx"),
        "{stderr}"
    );
    let out = bin()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--no-rrd",
            "--analytic-only",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(stderr.matches("warning:").count(), 1, "{stderr}");
}

#[test]
fn impossible_values_are_still_refused_and_the_message_is_printed_once() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("NegBenchmark.txt");
    std::fs::write(&path, benchmark_file(&[("mB", "mB = -1.0")], "")).unwrap();
    let out = bin()
        .args(["eigen", "--bicycle", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.matches("mB = -1").count(), 1, "{stderr}");
    assert!(stderr.contains("a mass >= 0 kg"), "{stderr}");
    // Not positive semi-definite (I_xz^2 > I_xx I_zz) is impossible, not a warning.
    let e =
        params_file::parse(&benchmark_file(&[("IBxz", "IBxz = 6.0")], ""), "x.txt").unwrap_err();
    assert!(matches!(e, ParamsFileError::Invalid { .. }), "{e}");
    assert!(e.to_string().contains("positive semi-definite"), "{e}");
}

#[test]
fn redundant_keys_are_checked_and_listed_as_ignored() {
    let b = presets::benchmark();
    let extra = format!(
        "IRzz = {:?}+/-0.0\nIFzz = {:?}\nyB = 0.0+/-0.0\nyH = 0.0\n",
        b.rear_wheel.inertia_diameter, b.front_wheel.inertia_diameter
    );
    let f = params_file::parse(&benchmark_file(&[], &extra), "RedBenchmark.txt").unwrap();
    same_parameters(&f.bicycle, &b);
    let keys: Vec<(&str, usize)> = f.ignored.iter().map(|k| (k.key.as_str(), k.line)).collect();
    assert_eq!(keys, [("IRzz", 27), ("IFzz", 28), ("yB", 29), ("yH", 30)]);
    assert!(f.ignored[0].reason.contains("IRxx") && f.ignored[0].reason.contains("checked"));
    // Within the stated uncertainties: accepted (0.0604 +/- 0.0002 against 0.0603).
    let f = params_file::parse(&benchmark_file(&[], "IRzz = 0.0604+/-0.0002\n"), "u.txt").unwrap();
    assert_eq!(f.ignored.len(), 1);
    // IRzz that is not IRxx: an error naming the file, the line and both keys.
    let e = params_file::parse(&benchmark_file(&[], "IRzz = 0.07\n"), "bad.txt")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("bad.txt:27:") && e.contains("IRzz = 0.07 must equal IRxx = 0.0603"),
        "{e}"
    );
    let e = params_file::parse(&benchmark_file(&[], "IFzz = 0.2\n"), "bad.txt")
        .unwrap_err()
        .to_string();
    assert!(e.contains("IFzz") && e.contains("IFxx"), "{e}");
    // yB that is not zero.
    let e = params_file::parse(&benchmark_file(&[], "yH = 0.01\n"), "bad.txt")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("bad.txt:27:") && e.contains("yH = 0.01 must be 0"),
        "{e}"
    );
    // Given twice is still an error.
    let e = params_file::parse(
        &benchmark_file(&[], "IRzz = 0.0603\nIRzz = 0.0603\n"),
        "d.txt",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("d.txt:28") && e.contains("twice"), "{e}");
}

#[test]
fn a_split_front_frame_is_ignored_and_the_benchmark_values_are_used() {
    let extra = "mG = 2.0+/-0.01\nxG = 0.95+/-0.01\nzG = -0.75\nIGxx = 0.05\nIGxz = -0.01\nIGyy = 0.06\nIGzz = 0.02\n\
                 mS = 2.0\nxS = 0.85\nzS = -0.65\nISxx = 0.01\nISxz = 0.002\nISyy = 0.011\nISzz = 0.003\nv = 5.0\n";
    let f = params_file::parse(&benchmark_file(&[], extra), "SplitBenchmark.txt").unwrap();
    same_parameters(&f.bicycle, &presets::benchmark());
    let keys: Vec<&str> = f.ignored.iter().map(|k| k.key.as_str()).collect();
    assert_eq!(
        keys,
        [
            "mG", "xG", "zG", "IGxx", "IGxz", "IGyy", "IGzz", "mS", "xS", "zS", "ISxx", "ISxz",
            "ISyy", "ISzz", "v"
        ]
    );
    assert!(f.ignored[0].reason.contains("split front frame"));
    // G + S = H is checked: these add to the benchmark's 4 kg at its (0.9, -0.7) m; with the
    // handlebar moved 10 cm forward the combined centre is 5 cm off, beyond the uncertainties.
    assert!(
        f.ignored[0].reason.contains("checked: G + S = H"),
        "{}",
        f.ignored[0].reason
    );
    let moved = extra.replace("xS = 0.85", "xS = 0.95");
    let g = params_file::parse(&benchmark_file(&[], &moved), "Moved.txt").unwrap();
    assert!(
        g.ignored[0].reason.contains("G + S disagree with H")
            && g.ignored[0].reason.contains("H is used"),
        "{}",
        g.ignored[0].reason
    );
    same_parameters(&g.bicycle, &presets::benchmark());
    // A key that is none of these is still an error naming it and what is allowed.
    let e = params_file::parse(&benchmark_file(&[], "mQ = 1.0\n"), "q.txt")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("q.txt:27") && e.contains("'mQ'") && e.contains("IRzz"),
        "{e}"
    );
    // `bikecheck bicycle` lists them.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("SplitBenchmark.txt");
    std::fs::write(&path, benchmark_file(&[], extra)).unwrap();
    let out = bin()
        .args(["bicycle", "--bicycle", path.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["ignored"].as_array().unwrap().len(), 15);
    assert_eq!(j["ignored"][0]["key"], "mG");
    assert_eq!(j["ignored"][0]["line"], 27);
}

#[test]
fn a_byte_order_mark_comments_and_averaged_values_are_read() {
    let text = format!("\u{feff}{}", benchmark_file(&[], ""));
    let f = params_file::parse(&text, "BomBenchmark.txt").expect("a UTF-8 BOM is accepted");
    same_parameters(&f.bicycle, &presets::benchmark());
    // Read from disk too (the BOM survives read_to_string).
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("BomBenchmark.txt");
    std::fs::write(&path, text.as_bytes()).unwrap();
    assert_eq!(params_file::load(&path).unwrap().bicycle.wheelbase, 1.02);
    // A trailing comment, and two weighings averaged as BicycleParameters does: the mean,
    // with the uncertainty of the mean of independent values, sqrt(0.3^2 + 0.4^2) / 2.
    let f = params_file::parse(
        &benchmark_file(
            &[("mB", "mB = 84.0+/-0.3, 86.0+/-0.4  # two weighings")],
            "# a comment line\n\n",
        ),
        "avg.txt",
    )
    .unwrap();
    assert_eq!(f.bicycle.rear_body.mass, 85.0);
    assert!((f.uncertainty["mB"] - 0.25).abs() < 1e-15);
}

/// BicycleParameters' YAML parameter set of the benchmark (`parameter_sets/` style).
const BENCHMARK_YAML: &str = "\u{feff}parameterization: benchmark  # the set of symbols
parameters: benchmark
rider: True
description: |
        The benchmark numerical parameters of Meijaard2007.
        Two lines of text: key: value lines here are not parameters.
values:
        IBxx: 9.2
        IBxz: 2.4
        IByy: 11.0
        IBzz: 2.8
        IFxx: 0.1405
        IFyy: 0.28
        IHxx: 0.05892
        IHxz: -0.00756
        IHyy: 0.06
        IHzz: 0.00708
        IRxx: 0.0603
        IRyy: 0.12
        c: 0.08
        g: 9.81
        lam: 0.31415926535897932385
        mB: 85.0
        mF: 3.0
        mH: 4.0
        mR: 2.0
        rF: 0.35
        rR: 0.3
        v: 5.0
        w: 1.02
        xB: 0.3
        xH: 0.9
        zB: -0.9
        zH: -0.7
";

#[test]
fn yaml_parameter_sets_are_read() {
    let f = params_file::parse_yaml(BENCHMARK_YAML, "benchmark-benchmark.yml").unwrap();
    assert_eq!(f.bicycle, presets::benchmark());
    assert_eq!(f.ignored.len(), 1);
    assert_eq!((f.ignored[0].key.as_str(), f.ignored[0].line), ("v", 29));
    // The flat form (keys at the top level, a comment first), uncertainties allowed.
    let flat: String = BENCHMARK_YAML
        .lines()
        .skip_while(|l| !l.starts_with("values:"))
        .skip(1)
        .map(|l| l.trim().replace("mB: 85.0", "mB: 85.0+/-0.5") + "\n")
        .collect();
    let flat = format!("# Parameters of the benchmark.\n{flat}");
    let f = params_file::parse_yaml(&flat, "benchmark-flat.yml").unwrap();
    assert_eq!(f.bicycle.name, "flat");
    same_parameters(&f.bicycle, &presets::benchmark());
    assert_eq!(f.uncertainty["mB"], 0.5);
    // From disk, by extension, through --bicycle.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("benchmark-benchmark.yml");
    std::fs::write(&path, BENCHMARK_YAML).unwrap();
    let b = params_file::resolve(path.to_str().unwrap()).unwrap();
    same_parameters(&b, &presets::benchmark());
    // Errors name the line: another parameterization, an unknown key, a bad number.
    let e = params_file::parse_yaml(
        &BENCHMARK_YAML.replace("parameterization: benchmark", "parameterization: principal"),
        "p.yml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("p.yml:1:") && e.contains("principal"), "{e}");
    let e = params_file::parse_yaml(&BENCHMARK_YAML.replace("IBxz: 2.4", "IBqq: 2.4"), "u.yml")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("u.yml:9:") && e.contains("IBqq"), "{e}");
    let e = params_file::parse_yaml(&BENCHMARK_YAML.replace("mB: 85.0", "mB: heavy"), "n.yml")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("n.yml:23:") && e.contains("heavy"), "{e}");
    let e = params_file::parse_yaml(&BENCHMARK_YAML.replace("        mB: 85.0\n", ""), "m.yml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing") && e.contains("mB"), "{e}");
}
