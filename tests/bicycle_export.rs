//! Writing bicycles for other tools: `bikecheck bicycle --json` names the parameters by their
//! Meijaard keys, `--export-benchmark` writes a BicycleParameters file that reads back to the
//! same bits, and `--export-mjcf` a MuJoCo model whose bodies are the 25 parameters (read back
//! from the XML here, and from MuJoCo's own compiled model where `python3 -c 'import mujoco'`
//! works), which rolls self-stably at 5 m/s and falls at 3 m/s as the benchmark bicycle does.

use bikecheck::bicycle::mjcf::{self, MjcfError, MjcfOptions};
use bikecheck::bicycle::{params_file, presets, Bicycle, PARAMETER_KEYS};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bikecheck"))
}

/// A scene whose bicycle is the benchmark with overrides that make every body distinct
/// (no two lengths or inertias alike, both products of inertia nonzero).
const SCENE: &str = "name = \"odd_bike\"\nduration = 1.0\ndt = 0.001\n\
[bicycle]\npreset = \"benchmark\"\n\
[bicycle.overrides]\nw = 1.0712345678901\nc = 0.0634567\nlam = 0.3321\nrR = 0.3103\nrF = 0.3457\n\
mB = 81.25\nxB = 0.3187\nzB = -0.9213\nIBxz = 1.789\nIBzz = 2.95\n\
mH = 4.37\nxH = 0.9312\nzH = -0.7411\nIHxz = -0.01123\nIHxx = 0.0612\nmF = 3.1\nIFxx = 0.1387\nIFyy = 0.2741\n\
[initial]\nspeed = 5.0\n";

fn write_scene(dir: &Path) -> String {
    let p = dir.join("odd_bike.toml");
    std::fs::write(&p, SCENE).unwrap();
    format!("scene:{}", p.display())
}

fn odd_bicycle(dir: &Path) -> (String, Bicycle) {
    let spec = write_scene(dir);
    let b = bikecheck::scene::resolve_bicycle_spec(&spec).unwrap();
    assert_eq!(b.trail, 0.0634567);
    (spec, b)
}

#[test]
fn bicycle_json_names_the_parameters_by_their_meijaard_keys() {
    let dir = tempfile::tempdir().unwrap();
    let (spec, b) = odd_bicycle(dir.path());
    let out = bin()
        .args(["bicycle", "--bicycle", &spec, "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(j["bicycle"], "benchmark");
    let p = j["parameters"].as_object().unwrap();
    assert_eq!(p.len(), 26);
    for k in PARAMETER_KEYS {
        assert_eq!(p[k].as_f64().unwrap(), b.get(k).unwrap(), "{k}");
    }
    // No parameter under bikecheck's own struct names any more.
    for old in [
        "front_assembly",
        "rear_wheel",
        "rear_body",
        "inertia_axle",
        "inertia_diameter",
    ] {
        assert!(!text.contains(old), "{old}");
    }
    // The derived quantities are still beside them.
    assert!((j["mass_properties"]["total_mass"].as_f64().unwrap() - 90.72).abs() < 1e-12);
    assert!(j["whipple"].is_object());
    assert_eq!(j["warnings"].as_array().unwrap().len(), 0);
}

#[test]
fn exported_benchmark_files_read_back_to_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let (spec, b) = odd_bicycle(dir.path());
    let file = dir.path().join("OddBenchmark.txt");
    let out = bin()
        .args(["bicycle", "--bicycle", &spec, "--export-benchmark"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let back = params_file::load(&file).unwrap();
    assert_eq!(back.bicycle.name, "Odd");
    for k in PARAMETER_KEYS {
        assert_eq!(
            back.bicycle.get(k).unwrap().to_bits(),
            b.get(k).unwrap().to_bits(),
            "{k}"
        );
    }
    assert!(back.ignored.is_empty() && back.warnings.is_empty());
    // Through --bicycle again: the file is a bicycle bikecheck reads like any other.
    let again = bikecheck::scene::resolve_bicycle_spec(file.to_str().unwrap()).unwrap();
    assert_eq!(again, back.bicycle);
    // `-` writes the same text to stdout, and nothing else.
    let out = bin()
        .args(["bicycle", "--bicycle", &spec, "--export-benchmark", "-"])
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        std::fs::read_to_string(&file).unwrap()
    );
    // Every preset, and a YAML set, round-trips too.
    for name in presets::PRESET_NAMES {
        let want = presets::by_name(name).unwrap();
        let f = params_file::parse(&params_file::to_text(&want), "x.txt").unwrap();
        for k in PARAMETER_KEYS {
            assert_eq!(
                f.bicycle.get(k).unwrap().to_bits(),
                want.get(k).unwrap().to_bits()
            );
        }
    }
}

/// One XML element of an MJCF file: name, attributes, and its enclosing bodies' names.
#[derive(Debug)]
struct Element {
    tag: String,
    attrs: BTreeMap<String, String>,
    bodies: Vec<String>,
}

/// A minimal reader of the elements of our own MJCF (no entities beyond the five, no CDATA).
fn read_xml(text: &str) -> Vec<Element> {
    let mut out = Vec::new();
    let mut stack: Vec<String> = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        if let Some(r) = rest.strip_prefix("<!--") {
            rest = &r[r.find("-->").expect("closed comment") + 3..];
            continue;
        }
        let end = rest.find('>').expect("closed tag");
        let tag_text = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag_text.strip_prefix('/') {
            if name.trim() == "body" {
                stack.pop();
            }
            continue;
        }
        let self_closing = tag_text.ends_with('/');
        let tag_text = tag_text.trim_end_matches('/');
        let mut parts = tag_text.splitn(2, char::is_whitespace);
        let tag = parts.next().unwrap().to_string();
        let mut attrs = BTreeMap::new();
        let mut a = parts.next().unwrap_or("");
        while let Some(eq) = a.find("=\"") {
            let key = a[..eq].trim().to_string();
            let v = &a[eq + 2..];
            let close = v.find('"').unwrap();
            attrs.insert(key, v[..close].to_string());
            a = &v[close + 1..];
        }
        out.push(Element {
            tag: tag.clone(),
            attrs: attrs.clone(),
            bodies: stack.clone(),
        });
        if tag == "body" && !self_closing {
            stack.push(attrs["name"].clone());
        }
    }
    out
}

fn numbers(s: &str) -> Vec<f64> {
    s.split_whitespace().map(|x| x.parse().unwrap()).collect()
}

/// What a model says about the bicycle, in the world frame (x forward, y left, z up).
#[derive(Debug, Default)]
struct ModelBodies {
    /// Per body: mass, mass centre, inertia tensor about the mass centre.
    bodies: BTreeMap<String, (f64, [f64; 3], [[f64; 3]; 3])>,
    steer_axis: [f64; 3],
    steer_anchor: [f64; 3],
    radii: BTreeMap<String, f64>,
    gravity: f64,
}

fn from_own_xml(xml: &str) -> ModelBodies {
    let els = read_xml(xml);
    let mut m = ModelBodies::default();
    let mut origin: BTreeMap<String, [f64; 3]> = BTreeMap::new();
    for e in &els {
        // Bodies are only translated: no orientation attribute anywhere.
        for rot in ["quat", "euler", "axisangle", "xyaxes", "zaxis", "iquat"] {
            assert!(!e.attrs.contains_key(rot), "{} has {rot}", e.tag);
        }
        let parent = e.bodies.last().map(|b| origin[b]).unwrap_or([0.0; 3]);
        let pos = e
            .attrs
            .get("pos")
            .map(|p| numbers(p))
            .unwrap_or(vec![0.0; 3]);
        let world = [parent[0] + pos[0], parent[1] + pos[1], parent[2] + pos[2]];
        match e.tag.as_str() {
            "body" => {
                origin.insert(e.attrs["name"].clone(), world);
            }
            "inertial" => {
                let i = match (e.attrs.get("fullinertia"), e.attrs.get("diaginertia")) {
                    (Some(f), None) => {
                        let f = numbers(f); // ixx iyy izz ixy ixz iyz
                        [[f[0], f[3], f[4]], [f[3], f[1], f[5]], [f[4], f[5], f[2]]]
                    }
                    (None, Some(d)) => {
                        let d = numbers(d);
                        [[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]]
                    }
                    _ => panic!("an inertial needs exactly one inertia"),
                };
                let mass: f64 = e.attrs["mass"].parse().unwrap();
                m.bodies
                    .insert(e.bodies.last().unwrap().clone(), (mass, world, i));
            }
            "joint" if e.attrs.get("name").map(String::as_str) == Some("steer") => {
                let a = numbers(&e.attrs["axis"]);
                let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                m.steer_axis = [a[0] / n, a[1] / n, a[2] / n];
                m.steer_anchor = world;
            }
            "geom" if e.attrs.get("type").map(String::as_str) == Some("ellipsoid") => {
                let s = numbers(&e.attrs["size"]);
                assert_eq!(s[0], s[2], "a tyre is round in its plane");
                m.radii.insert(e.bodies.last().unwrap().clone(), s[0]);
            }
            "option" => m.gravity = -numbers(&e.attrs["gravity"])[2],
            _ => {}
        }
    }
    m
}

/// Compare a model's bodies with the 25 parameters; returns the largest relative error.
fn compare(m: &ModelBodies, b: &Bicycle, tol: f64) -> f64 {
    let mut worst = 0.0f64;
    let mut check = |what: &str, got: f64, want: f64| {
        let err = (got - want).abs() / want.abs().max(1.0);
        worst = worst.max(err);
        assert!(err <= tol, "{what}: {got} against {want}");
    };
    // The benchmark's axes turned by pi about x: (x, -y, -z), and I_xz changes sign.
    let body = |bd: &bikecheck::bicycle::Body| {
        (
            bd.mass,
            [bd.x, 0.0, -bd.z],
            [
                [bd.ixx, 0.0, -bd.ixz],
                [0.0, bd.iyy, 0.0],
                [-bd.ixz, 0.0, bd.izz],
            ],
        )
    };
    let wheel = |w: &bikecheck::bicycle::Wheel, x: f64| {
        let (d, a) = (w.inertia_diameter, w.inertia_axle);
        (
            w.mass,
            [x, 0.0, w.radius],
            [[d, 0.0, 0.0], [0.0, a, 0.0], [0.0, 0.0, d]],
        )
    };
    let want = [
        ("rear_frame", body(&b.rear_body)),
        ("rear_wheel", wheel(&b.rear_wheel, 0.0)),
        ("front_frame", body(&b.front_assembly)),
        ("front_wheel", wheel(&b.front_wheel, b.wheelbase)),
    ];
    assert_eq!(m.bodies.len(), 4);
    let mut total = 0.0;
    for (name, (mass, com, inertia)) in want {
        let (gm, gc, gi) = m.bodies[name];
        total += gm;
        check(&format!("{name} mass"), gm, mass);
        for i in 0..3 {
            check(&format!("{name} mass centre {i}"), gc[i], com[i]);
            for j in 0..3 {
                check(&format!("{name} inertia {i}{j}"), gi[i][j], inertia[i][j]);
            }
        }
    }
    check("total mass", total, b.mass_properties().total_mass);
    // Steer axis: tilted back by lam, pointing down; it meets the ground at w + c.
    let lam = b.steer_axis_tilt;
    let a = m.steer_axis;
    check("steer axis x", a[0], lam.sin());
    check("steer axis y", a[1], 0.0);
    check("steer axis z", a[2], -lam.cos());
    let t = -m.steer_anchor[2] / a[2];
    let x_ground = m.steer_anchor[0] + t * a[0];
    let front_hub_x = m.bodies["front_wheel"].1[0];
    check("trail", x_ground - front_hub_x, b.trail);
    check("wheelbase", front_hub_x, b.wheelbase);
    check("rear radius", m.radii["rear_wheel"], b.rear_wheel.radius);
    check("front radius", m.radii["front_wheel"], b.front_wheel.radius);
    check("gravity", m.gravity, b.gravity);
    worst
}

#[test]
fn the_mjcf_bodies_are_the_25_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let (spec, b) = odd_bicycle(dir.path());
    let file = dir.path().join("odd.xml");
    let out = bin()
        .args(["bicycle", "--bicycle", &spec, "--export-mjcf"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let xml = std::fs::read_to_string(&file).unwrap();
    let worst = compare(&from_own_xml(&xml), &b, 1e-15);
    eprintln!("own XML against the parameters: largest relative error {worst:.1e}");
    // The benchmark preset too, and its steer axis position by hand: at the front hub's
    // height (0.35 m) the axis is 0.35 tan(pi/10) = 0.113722 m behind the ground point
    // 1.10 m, so 0.033722 m behind the hub.
    let bench = mjcf::to_mjcf(&presets::benchmark(), &MjcfOptions::default()).unwrap();
    compare(&from_own_xml(&bench), &presets::benchmark(), 1e-15);
    let m = from_own_xml(&bench);
    assert!((m.steer_anchor[0] - (1.02 - 0.033721893681517)).abs() < 1e-12);
}

#[test]
fn the_mjcf_export_refuses_what_mujoco_cannot_hold() {
    match mjcf::to_mjcf(&presets::tms(), &MjcfOptions::default()) {
        Err(MjcfError::Unsupported { field, why, .. }) => {
            assert_eq!(field, "rR");
            assert!(why.contains("radius"), "{why}");
        }
        other => panic!("{other:?}"),
    }
    let mut b = presets::benchmark();
    b.rear_body.iyy = 13.0; // 2.8 + 9.2 + ... : principal moments break A + B >= C
    let b_principal =
        bikecheck::bicycle::principal_moments(&bikecheck::bicycle::body_tensor(&b.rear_body));
    assert!(b_principal[0] + b_principal[1] < 13.0);
    let e = mjcf::to_mjcf(&b, &MjcfOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("IBxx") && e.contains("triangle inequality"),
        "{e}"
    );
    let e = mjcf::to_mjcf(
        &presets::benchmark(),
        &MjcfOptions {
            contact_time_constant: 0.001,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("two time steps"), "{e}");
}

/// `python3` (or `$BIKECHECK_PYTHON`) when it can import mujoco; otherwise a printed reason.
fn mujoco_python() -> Option<String> {
    let python = std::env::var("BIKECHECK_PYTHON").unwrap_or_else(|_| "python3".into());
    match Command::new(&python)
        .args(["-c", "import mujoco; print(mujoco.__version__)"])
        .output()
    {
        Ok(o) if o.status.success() => {
            eprintln!("MuJoCo {}", String::from_utf8_lossy(&o.stdout).trim());
            Some(python)
        }
        _ => {
            eprintln!(
                "skipped: `{python} -c 'import mujoco'` fails (pip install mujoco, or set BIKECHECK_PYTHON)"
            );
            None
        }
    }
}

fn run_python(python: &str, script: &str, args: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("script.py");
    std::fs::write(&path, script).unwrap();
    let out = Command::new(python).arg(&path).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// MuJoCo's compiled model: each body's mass, mass centre and inertia tensor in the world
/// frame at the reference configuration (R diag(body_inertia) R^T), the steer joint's axis
/// and anchor, the tyre radii, gravity.
const COMPILED: &str = r#"
import json, sys
import mujoco, numpy as np
m = mujoco.MjModel.from_xml_path(sys.argv[1])
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
bodies = {}
for i in range(1, m.nbody):
    R = d.ximat[i].reshape(3, 3)
    bodies[m.body(i).name] = [float(m.body_mass[i]), d.xipos[i].tolist(),
                              (R @ np.diag(m.body_inertia[i]) @ R.T).tolist()]
j = m.joint("steer").id
radii = {m.body(m.geom_bodyid[g]).name: float(m.geom_size[g][0])
         for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_ELLIPSOID}
print(json.dumps({"bodies": bodies, "axis": d.xaxis[j].tolist(), "anchor": d.xanchor[j].tolist(),
                  "radii": radii, "gravity": float(-m.opt.gravity[2]),
                  "total_mass": float(m.body_mass.sum())}))
"#;

#[test]
fn mujocos_compiled_model_has_the_25_parameters() {
    let Some(python) = mujoco_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (_, mut odd) = odd_bicycle(dir.path());
    odd.name = "odd_bike".into();
    for b in [odd, presets::benchmark(), presets::huang()] {
        let file = dir.path().join(format!("{}.xml", b.name));
        std::fs::write(&file, mjcf::to_mjcf(&b, &MjcfOptions::default()).unwrap()).unwrap();
        let j = run_python(&python, COMPILED, &[file.to_str().unwrap()]);
        let v3 = |v: &serde_json::Value| -> [f64; 3] {
            let a = v.as_array().unwrap();
            [0, 1, 2].map(|i| a[i].as_f64().unwrap())
        };
        let mut m = ModelBodies::default();
        for (name, v) in j["bodies"].as_object().unwrap() {
            let rows = v[2].as_array().unwrap();
            m.bodies.insert(
                name.clone(),
                (
                    v[0].as_f64().unwrap(),
                    v3(&v[1]),
                    [0, 1, 2].map(|i| v3(&rows[i])),
                ),
            );
        }
        m.steer_axis = v3(&j["axis"]);
        m.steer_anchor = v3(&j["anchor"]);
        for (name, r) in j["radii"].as_object().unwrap() {
            m.radii.insert(name.clone(), r.as_f64().unwrap());
        }
        m.gravity = j["gravity"].as_f64().unwrap();
        // MuJoCo diagonalises each inertia and composes the frames: agreement to rounding.
        let worst = compare(&m, &b, 1e-12);
        eprintln!("{}: MuJoCo's compiled model against the parameters: largest relative error {worst:.1e}", b.name);
        assert!((j["total_mass"].as_f64().unwrap() - b.mass_properties().total_mass).abs() < 1e-12);
    }
}

/// Start from the file's keyframe `rolling`, roll upright 1 s (MuJoCo's soft contacts
/// settle), add 0.5 rad/s of roll rate, run 10 s at the file's 1 ms step; print the largest
/// |roll| over the first and the last 2 s, and over the whole run.
const ROLL: &str = r#"
import json, math, sys
import mujoco, numpy as np
m = mujoco.MjModel.from_xml_path(sys.argv[1])
d = mujoco.MjData(m)
mujoco.mj_resetDataKeyframe(m, d, m.key("rolling").id)
mujoco.mj_forward(m, d)
mujoco.mj_step(m, d, int(round(1.0 / m.opt.timestep)))
b = m.body("rear_frame").id
d.qvel[3] += 0.5
n = int(round(10.0 / m.opt.timestep))
roll = np.empty(n)
for k in range(n):
    mujoco.mj_step(m, d)
    R = d.xmat[b].reshape(3, 3)
    roll[k] = math.asin(max(-1.0, min(1.0, R[2, 1])))
w = n // 5
print(json.dumps({"first": float(np.abs(roll[:w]).max()), "last": float(np.abs(roll[-w:]).max()),
                  "max": float(np.abs(roll).max())}))
"#;

#[test]
fn the_benchmark_in_mujoco_rolls_self_stably_at_5_m_s_and_falls_at_3() {
    let Some(python) = mujoco_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut got = Vec::new();
    for speed in ["5", "3"] {
        let file = dir.path().join(format!("bench{speed}.xml"));
        let out = bin()
            .args(["bicycle", "--export-mjcf"])
            .arg(&file)
            .args(["--mjcf-speed", speed])
            .output()
            .unwrap();
        assert!(out.status.success());
        let j = run_python(&python, ROLL, &[file.to_str().unwrap()]);
        let f = |k: &str| j[k].as_f64().unwrap();
        eprintln!(
            "{speed} m/s: largest |roll| {:.4} rad in the first 2 s, {:.4} in the last 2 s, {:.4} overall",
            f("first"),
            f("last"),
            f("max")
        );
        got.push((f("first"), f("last"), f("max")));
    }
    // Inside the self-stable band (4.29-6.02 m/s) the kick dies away...
    let (first, last, max) = got[0];
    assert!(max < 0.2 && last < 0.1 * first, "{got:?}");
    // ...below the weave speed it grows until the bicycle falls.
    let (first3, _, max3) = got[1];
    assert!(max3 > 0.5 && first3 > 2.0 * first, "{got:?}");
}
