//! The bicycle description: presets validate, every invalid class is rejected with the field
//! named, BicycleParameters import reproduces the benchmark, derived quantities against hand
//! computations from Meijaard 2007 Appendix A.

use bikecheck::bicycle::{params_file, presets, ParameterError, PARAMETER_KEYS};

fn table1() -> serde_json::Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/meijaard2007.json"
    ))
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn every_preset_validates() {
    for name in presets::PRESET_NAMES {
        let b = presets::by_name(name).unwrap();
        b.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(presets::describe(name).is_some());
    }
}

#[test]
fn benchmark_preset_equals_table1() {
    let b = presets::benchmark();
    let t = table1();
    for v in t["table1_parameters"]["values"].as_array().unwrap() {
        let key = v["key"].as_str().unwrap();
        if key == "v" {
            continue;
        }
        let want = match &v["value"] {
            serde_json::Value::String(s) if s == "pi/10" => std::f64::consts::PI / 10.0,
            other => other.as_f64().unwrap(),
        };
        assert_eq!(b.get(key).unwrap(), want, "{key}");
    }
}

#[test]
fn huang_preset_meets_huangs_assumptions() {
    let b = presets::huang();
    assert_eq!(b.steer_axis_tilt, 0.0);
    assert_eq!(b.trail, 0.0);
    assert_eq!(b.rear_wheel.radius, b.front_wheel.radius);
    let total = b.mass_properties().total_mass;
    for m in [b.rear_wheel.mass, b.front_wheel.mass, b.front_assembly.mass] {
        assert!(m <= 0.01 * total);
    }
    assert_eq!(b.rear_body, presets::benchmark().rear_body);
}

fn rejects(key: &str, value: f64) -> String {
    let mut b = presets::benchmark();
    b.set(key, value).unwrap();
    match b.validate() {
        Err(ParameterError::Invalid { field, .. }) => field,
        other => panic!("{key} = {value} accepted: {other:?}"),
    }
}

#[test]
fn each_invalid_class_is_rejected_with_the_field_named() {
    assert_eq!(rejects("mB", -1.0), "mB");
    assert_eq!(rejects("rF", -0.1), "rF");
    assert_eq!(rejects("w", 0.0), "w");
    assert_eq!(rejects("lam", 1.6), "lam");
    assert_eq!(rejects("g", 0.0), "g");
    assert_eq!(rejects("IBxx", f64::NAN), "IBxx");
    assert_eq!(rejects("c", f64::INFINITY), "c");
    // Not positive semi-definite: Ixz^2 > Ixx Izz.
    assert!(rejects("IBxz", 6.0).starts_with("IBxx"));
    // Triangle inequality: a wheel's axle inertia above twice its diameter inertia.
    assert!(rejects("IRyy", 0.2).starts_with("IRxx"));
    // Total mass zero.
    let mut b = presets::tms();
    b.rear_body.mass = 0.0;
    b.front_assembly.mass = 0.0;
    assert!(
        matches!(b.validate(), Err(ParameterError::Invalid { field, .. }) if field.contains("mR+mB"))
    );
    // Messages say what is allowed.
    let mut b = presets::benchmark();
    b.set("mH", -2.0).unwrap();
    let msg = b.validate().unwrap_err().to_string();
    assert!(
        msg.contains("mH") && msg.contains("-2") && msg.contains(">= 0"),
        "{msg}"
    );
}

#[test]
fn bicycleparameters_import_reproduces_the_benchmark() {
    // The file as BicycleParameters ships it (data/bicycles/Benchmark/Parameters).
    let text = "w = 1.02+/-0.0\nc = 0.08+/-0.0\nlam = 0.314159265358979323846+/-0.0\ng = 9.81+/-0.0\nrR = 0.3+/-0.0\nmR = 2.0+/-0.0\nIRxx = 0.0603+/-0.0\nIRyy = 0.12+/-0.0\nxB = 0.3+/-0.0\nzB = -0.9+/-0.0\nmB = 85.0+/-0.0\nIBxx = 9.2+/-0.0\nIByy = 11.0+/-0.0\nIBzz = 2.8+/-0.0\nIBxz = 2.4+/-0.0\nxH = 0.9+/-0.0\nzH = -0.7+/-0.0\nmH = 4.0+/-0.0\nIHxx = 0.05892+/-0.0\nIHyy = 0.06+/-0.0\nIHzz = 0.00708+/-0.0\nIHxz = -0.00756+/-0.0\nrF = 0.35+/-0.0\nmF = 3.0+/-0.0\nIFxx = 0.1405+/-0.0\nIFyy = 0.28+/-0.0\n";
    let f = params_file::parse(text, "BenchmarkBenchmark.txt").unwrap();
    let mut want = presets::benchmark();
    want.name = "Benchmark".into();
    assert_eq!(f.bicycle, want);
    assert_eq!(f.uncertainty.len(), 26);
    // Round trip through our own writer.
    let again = params_file::parse(&params_file::to_text(&want), "x.txt").unwrap();
    for k in PARAMETER_KEYS {
        assert_eq!(again.bicycle.get(k).unwrap(), want.get(k).unwrap());
    }
    // Uncertainties are kept.
    let f =
        params_file::parse(&text.replace("mB = 85.0+/-0.0", "mB = 85.0+/-0.5"), "x.txt").unwrap();
    assert_eq!(f.uncertainty["mB"], 0.5);
}

#[test]
fn bicycleparameters_import_names_unknown_and_missing_keys() {
    let e = params_file::parse("w = 1.0\nfoo = 2\n", "bad.txt")
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.txt:2") && e.contains("foo"), "{e}");
    let e = params_file::parse("w = 1.0\n", "short.txt")
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing") && e.contains("IFyy"), "{e}");
    let e = params_file::parse("w = abc\n", "nan.txt")
        .unwrap_err()
        .to_string();
    assert!(e.contains("nan.txt:1") && e.contains("abc"), "{e}");
    let e = params_file::parse("w = 1\nw = 2\n", "dup.txt")
        .unwrap_err()
        .to_string();
    assert!(e.contains("twice"), "{e}");
}

#[test]
fn derived_quantities_match_appendix_a_by_hand() {
    let b = presets::benchmark();
    let mp = b.mass_properties();
    // m_T = 2 + 85 + 4 + 3 = 94; x_T = (85*0.3 + 4*0.9 + 3*1.02)/94; z_T = (-0.6 - 76.5 - 2.8 - 1.05)/94.
    assert!((mp.total_mass - 94.0).abs() < 1e-12);
    assert!((mp.x - (25.5 + 3.6 + 3.06) / 94.0).abs() < 1e-12);
    assert!((mp.z - (-0.6 - 76.5 - 2.8 - 1.05) / 94.0).abs() < 1e-12);
    // T_xx = 0.0603 + 9.2 + 0.05892 + 0.1405 + 2*0.09 + 85*0.81 + 4*0.49 + 3*0.1225.
    let txx = 0.0603 + 9.2 + 0.05892 + 0.1405 + 0.18 + 68.85 + 1.96 + 0.3675;
    assert!((mp.txx - txx).abs() < 1e-12);
    // T_xz = 2.4 - 0.00756 - 85*0.3*(-0.9) - 4*0.9*(-0.7) + 3*1.02*0.35.
    let txz = 2.4 - 0.00756 + 22.95 + 2.52 + 1.071;
    assert!((mp.txz - txz).abs() < 1e-12);
    // The parallel-axis theorem: inertia about the mass centre plus m h^2 is T_xx.
    assert!((mp.ixx_mass_centre() + mp.total_mass * mp.z * mp.z - mp.txx).abs() < 1e-12);
}
