//! Sweeps end to end: a 3 x 3 sweep of Huang's bicycle with the rider (initial lean x speed,
//! 3 s each): the files, the physics of the map, job-count and shard independence (merge is
//! byte-identical to a single run), resume after a kill, and the sweep file's error messages.

use bikecheck::sweep::exec::{self, ExecOptions};
use bikecheck::sweep::{output, Shard, Sweep};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const SMALL: &str = r#"
name = "small"
description = "3 x 3 test sweep"
scene = "huang_balance"
models = ["huang", "astrom", "whipple"]

[set]
duration = 3.0

[axis1]
key = "initial.roll"
label = "initial lean"
unit = "deg"
start = 2.0
stop = 30.0
steps = 3

[axis2]
key = "initial.speed"
label = "speed"
unit = "m/s"
start = 3.0
stop = 6.0
steps = 3
"#;

/// The outputs compared byte for byte between ways of running the sweep.
const OUTPUTS: [&str; 7] = [
    "cases.csv",
    "summary.json",
    "sweep.json",
    "huang.png",
    "astrom.png",
    "whipple.png",
    "engine.png",
];

/// A folder that lives as long as the test process (the reference run is shared).
fn scratch() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| tempfile::tempdir().expect("tempdir"))
        .path()
}

fn sweep_file() -> PathBuf {
    let p = scratch().join("small.toml");
    if !p.exists() {
        let tmp = scratch().join(format!("small.toml.{:?}", std::thread::current().id()));
        std::fs::write(&tmp, SMALL).expect("write sweep");
        std::fs::rename(&tmp, &p).expect("rename sweep");
    }
    p
}

fn small() -> Sweep {
    Sweep::parse(SMALL, "small.toml", scratch()).expect("valid sweep")
}

fn opts(out: &Path, jobs: usize, shard: Option<Shard>) -> ExecOptions {
    ExecOptions {
        out: out.to_path_buf(),
        jobs,
        shard,
        resume: false,
        progress: false,
    }
}

/// The single, uninterrupted run with 2 jobs, made once.
fn reference() -> &'static Path {
    static REF: OnceLock<PathBuf> = OnceLock::new();
    REF.get_or_init(|| {
        let out = scratch().join("reference");
        let done = exec::execute(&small(), &opts(&out, 2, None)).expect("sweep runs");
        assert_eq!(done.ran, 9);
        output::finish(std::slice::from_ref(&out), &out).expect("outputs");
        out
    })
}

fn assert_same_outputs(a: &Path, b: &Path) {
    for f in OUTPUTS {
        let x = std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{}: {e}", a.join(f).display()));
        let y = std::fs::read(b.join(f)).unwrap_or_else(|e| panic!("{}: {e}", b.join(f).display()));
        assert!(
            x == y,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

fn csv_rows(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(dir.join("cases.csv")).expect("cases.csv");
    let header = r
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let rows = r
        .records()
        .map(|rec| rec.expect("row").iter().map(String::from).collect())
        .collect();
    (header, rows)
}

#[test]
fn small_sweep_writes_every_output_and_the_map_follows_the_physics() {
    let dir = reference();
    for f in OUTPUTS {
        let len = std::fs::metadata(dir.join(f)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{f} missing or empty");
    }
    for i in 0..9 {
        assert!(exec::case_path(dir, i).exists(), "case file {i} missing");
    }
    let (header, rows) = csv_rows(dir);
    assert_eq!(rows.len(), 9);
    assert_eq!(header[1], "initial.roll (deg)");
    assert_eq!(header[2], "initial.speed (m/s)");
    let col = |name: &str| header.iter().position(|h| h == name).expect(name);
    let (lean, speed, whipple) = (
        col("initial.roll (deg)"),
        col("initial.speed (m/s)"),
        col("whipple.relative_rms"),
    );
    // A linear model's error relative to the signal grows with the amplitude of the motion
    // (the neglected terms are of higher order in the lean): at every speed the Whipple error
    // grows with the initial lean, among the cases the engine rides through (a case whose
    // engine bicycle falls is compared only up to the fall: at 30 deg and 3 m/s the rider
    // spins the handlebar past 90 deg within 0.1 s).
    let fell = col("engine_fell");
    assert_eq!(
        rows.iter().filter(|r| r[fell] == "true").count(),
        1,
        "only 30 deg at 3 m/s falls"
    );
    for s in ["3", "4.5", "6"] {
        let mut line: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r[speed] == s && r[fell] == "false")
            .map(|r| (r[lean].parse().unwrap(), r[whipple].parse().unwrap()))
            .collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert_eq!(line.len(), if s == "3" { 2 } else { 3 });
        assert!(
            line.windows(2).all(|w| w[1].1 > w[0].1),
            "whipple error not increasing with lean at {s} m/s: {line:?}"
        );
        // At 2 deg the linear models are well within 5 %.
        assert!(line[0].1 < 0.05, "whipple at 2 deg, {s} m/s: {}", line[0].1);
    }
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let models = summary["models"].as_array().unwrap();
    // The three models and the engine's own error against whipple_nonlinear.
    assert_eq!(models.len(), 4);
    assert_eq!(models[3]["model"], "engine");
    // The engine's own error is measured in every case, and at 2 deg it is far inside 5 %.
    let engine = col("engine.relative_rms");
    for r in &rows {
        let e: f64 = r[engine].parse().unwrap();
        assert!(e.is_finite() && e >= 0.0, "{r:?}");
        if r[lean] == "2" {
            assert!(e < 0.02, "engine error at 2 deg: {r:?}");
        }
    }
    let whipple_b = models.iter().find(|m| m["model"] == "whipple").unwrap()["boundary"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(whipple_b.len(), 3, "one boundary point per speed");
    for b in &whipple_b {
        let status = b["status"].as_str().unwrap();
        assert_ne!(status, "fails_at_start", "whipple valid at 2 deg: {b}");
        let v = b["max_valid"].as_f64().unwrap();
        assert!((2.0..=30.0).contains(&v), "{b}");
    }
    assert_eq!(summary["sweep"]["tolerance"], 0.05);
    assert_eq!(summary["sweep"]["cases"], 9);
}

#[test]
fn shards_merged_are_byte_identical_to_one_run() {
    let reference = reference();
    let sweep = small();
    let mut dirs = Vec::new();
    for k in 1..=3 {
        let d = scratch().join(format!("shard{k}"));
        let shard = Some(Shard { index: k, count: 3 });
        let done = exec::execute(&sweep, &opts(&d, 1, shard)).expect("shard runs");
        assert_eq!(done.ran, 3, "shard {k}/3 runs a third of 9 cases");
        dirs.push(d);
    }
    // Merging before every shard has finished is refused, naming what is missing.
    let early = output::finish(&dirs[..2], &scratch().join("early")).unwrap_err();
    assert!(early.to_string().contains("3 of 9 cases"), "{early}");
    let merged = scratch().join("merged");
    output::finish(&dirs, &merged).expect("merge");
    // Reference: 2 jobs in one run; shards: 1 job each.
    assert_same_outputs(reference, &merged);
}

#[test]
fn a_killed_sweep_resumes_without_losing_finished_cases() {
    let reference = reference();
    let file = sweep_file();
    let out = scratch().join("killed");
    let bin = env!("CARGO_BIN_EXE_bikecheck");
    let mut child = Command::new(bin)
        .args(["sweep", file.to_str().unwrap(), "--jobs", "1", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start bikecheck");
    let count = |d: &Path| {
        std::fs::read_dir(d.join("cases"))
            .map(|r| {
                r.filter_map(Result::ok)
                    .filter(|e| e.file_name().to_string_lossy().ends_with(".json"))
                    .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
                    .count()
            })
            .unwrap_or(0)
    };
    let start = Instant::now();
    while count(&out) < 2 && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().expect("kill");
    child.wait().expect("wait");
    let finished = count(&out);
    assert!(
        (2..9).contains(&finished),
        "expected to kill the sweep midway, {finished} of 9 cases were finished"
    );
    // Every finished case file is whole, and kept as it is by the resumed run.
    let before: Vec<(usize, Vec<u8>)> = (0..9)
        .filter_map(|i| std::fs::read(exec::case_path(&out, i)).ok().map(|b| (i, b)))
        .collect();
    assert_eq!(before.len(), finished);
    for (i, b) in &before {
        serde_json::from_slice::<serde_json::Value>(b)
            .unwrap_or_else(|e| panic!("case {i} torn: {e}"));
    }
    let resumed = Command::new(bin)
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--jobs",
            "2",
            "--resume",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("resume");
    let stderr = String::from_utf8_lossy(&resumed.stderr);
    assert!(resumed.status.success(), "resume failed: {stderr}");
    let expect = format!("ran {} of 9 cases", 9 - finished);
    assert!(stderr.contains(&expect), "expected '{expect}' in: {stderr}");
    assert!(
        stderr.contains(&format!("{finished} already finished")),
        "{stderr}"
    );
    for (i, b) in &before {
        assert_eq!(
            &std::fs::read(exec::case_path(&out, *i)).unwrap(),
            b,
            "case {i} rewritten"
        );
    }
    assert_same_outputs(reference, &out);
}

#[test]
fn sweep_file_errors_name_the_file_the_line_and_the_key() {
    let dir = scratch();
    let err = |text: &str| Sweep::parse(text, "bad.toml", dir).unwrap_err().to_string();

    let unknown = err(&SMALL.replace("steps = 3\n\n[axis2]", "steps = 3\nstpes = 4\n\n[axis2]"));
    assert!(
        unknown.contains("bad.toml") && unknown.contains("stpes"),
        "{unknown}"
    );

    // A range the scene rejects: the error points at the axis and quotes the scene's rule.
    let speed = err(&SMALL.replace("stop = 6.0", "stop = 80.0"));
    assert!(speed.contains("bad.toml:19: key 'axis2.key'"), "{speed}");
    assert!(speed.contains("0 to 50 m/s"), "{speed}");

    let key = err(&SMALL.replace("key = \"initial.roll\"", "key = \"initial.rol\""));
    assert!(key.contains("axis1.key") && key.contains("rol"), "{key}");

    let log = err(&SMALL.replace("start = 2.0", "start = 0.0\nspacing = \"log\""));
    assert!(
        log.contains("bad.toml:14: key 'axis1.start' = 0") && log.contains("log"),
        "{log}"
    );

    let steps = err(&SMALL.replace("steps = 3\n\n[axis2]", "steps = 1\n\n[axis2]"));
    assert!(
        steps.contains("bad.toml:16: key 'axis1.steps' = 1"),
        "{steps}"
    );

    let model = err(&SMALL.replace("\"astrom\"", "\"astorm\""));
    assert!(
        model.contains("key 'models'") && model.contains("whipple"),
        "{model}"
    );

    let scene = err(&SMALL.replace("\"huang_balance\"", "\"nope\""));
    assert!(
        scene.contains("key 'scene'") && scene.contains("huang_balance"),
        "{scene}"
    );

    let state = err(&SMALL.replace("models = [", "state = \"pitch\"\nmodels = ["));
    assert!(
        state.contains("key 'state'") && state.contains("roll_rate"),
        "{state}"
    );

    let set = err(&SMALL.replace("duration = 3.0", "duration = -1.0"));
    assert!(set.contains("duration"), "{set}");
}

#[test]
fn a_folder_of_another_sweep_is_refused() {
    let out = scratch().join("other");
    let one = small();
    let other = Sweep::parse(
        &SMALL.replace("stop = 30.0", "stop = 20.0"),
        "o.toml",
        scratch(),
    )
    .unwrap();
    // Prepare the folder for `one` with a single shard of 9 (one case, quick).
    let shard = Some(Shard { index: 1, count: 9 });
    exec::execute(&one, &opts(&out, 1, shard)).expect("first sweep");
    let e = exec::execute(&other, &opts(&out, 1, shard)).unwrap_err();
    assert!(e.to_string().contains("another sweep"), "{e}");
}

#[test]
fn shipped_sweeps_load() {
    for (name, _) in bikecheck::sweep::EMBEDDED_SWEEPS {
        let s = Sweep::load(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(s.case_count() >= 4, "{name}");
        let f = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(format!("{name}.toml"));
        Sweep::load(f.to_str().unwrap()).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
    }
}

#[test]
fn the_sweep_recording_holds_each_models_map_cases_and_boundary() {
    let reference = reference();
    // Merged into a folder of its own: rewriting the shared reference folder's outputs here
    // raced with the tests that compare against them (PNGs are written in place).
    let out = scratch().join("recorded");
    let written = output::finish(&[reference.to_path_buf()], &out).expect("outputs");
    let rrd = scratch().join("small.rrd");
    let bytes = bikecheck::sweep::record::record_sweep(&written, &out, &rrd).expect("record");
    assert!(bytes > 0);
    // Decoded with rerun's own decoder.
    let rows = bikecheck::record::entity_row_counts(&rrd).expect("decodes");
    for model in ["huang", "astrom", "whipple"] {
        for path in [
            format!("/maps/{model}/grid"),
            format!("/plane/{model}/cases"),
        ] {
            assert_eq!(rows.get(&path), Some(&1), "{path}: {rows:?}");
        }
    }
    // Astrom and Whipple hold at small lean in this sweep, so they have a boundary curve.
    assert!(rows.contains_key("/plane/whipple/boundary"), "{rows:?}");
    assert!(rows.contains_key("/summary"));
    assert!(bikecheck::record::has_valid_footer(&rrd).unwrap());

    // The map is the metric grid as values: shape [axis 2, axis 1], axis 2's largest value in
    // row 0; every case's cell holds its metric.
    let s = &written.settings;
    let (v1, v2) = (&s.axes[0].values, &s.axes[1].values);
    let grids = bikecheck::record::read_component::<rerun::components::TensorData>(
        &rrd,
        "/maps/whipple/grid",
        rerun::Tensor::descriptor_data().component,
    )
    .unwrap();
    assert_eq!(grids.len(), 1);
    let grid = &grids[0].0;
    assert_eq!(grid.shape(), [v2.len() as u64, v1.len() as u64]);
    let mut checked = 0;
    for c in &written.cases {
        let i = v1.iter().position(|v| *v == c.values[0]).unwrap() as u64;
        let j = (v2.len() - 1 - v2.iter().position(|v| *v == c.values[1]).unwrap()) as u64;
        let got = grid.get(&[j, i]).expect("cell in the grid").as_f64();
        match c.models.get("whipple").and_then(|o| o.metric) {
            Some(m) => {
                assert_eq!(got, m, "cell {j},{i}");
                checked += 1;
            }
            None => assert!(got.is_nan()),
        }
    }
    assert!(checked > 0);
    // Its colours span 0 to twice the sweep's tolerance, whatever a runaway case holds.
    let ranges = bikecheck::record::read_component::<rerun::components::ValueRange>(
        &rrd,
        "/maps/whipple/grid",
        rerun::Tensor::descriptor_value_range().component,
    )
    .unwrap();
    assert_eq!(ranges.len(), 1);
    assert_eq!(
        [ranges[0].start(), ranges[0].end()],
        [0.0, 2.0 * s.tolerance]
    );

    // The case plane has axes: ticks at the axes' own values, with units, and titles.
    let labels = |entity: &str| -> Vec<String> {
        bikecheck::record::read_component::<rerun::components::Text>(
            &rrd,
            entity,
            rerun::Points2D::descriptor_labels().component,
        )
        .unwrap()
        .into_iter()
        .map(|t| t.as_str().to_string())
        .collect()
    };
    let x_ticks = labels("/plane/whipple/axes/x_ticks");
    let a1 = &s.axes[0];
    assert!(x_ticks.len() >= 2, "{x_ticks:?}");
    assert!(
        x_ticks.iter().all(|t| t.ends_with(a1.unit.as_str())),
        "{x_ticks:?}"
    );
    assert!(!labels("/plane/whipple/axes/y_ticks").is_empty());
    let titles = labels("/plane/whipple/axes/titles");
    assert!(titles.iter().any(|t| t.contains(&a1.title())), "{titles:?}");
    assert!(
        titles.iter().any(|t| t.contains(&s.axes[1].title())),
        "{titles:?}"
    );

    // The boundary table is a markdown table (a grid in the viewer), not wrapped fixed-width
    // text: a header row with every model and one row per axis-2 value.
    let text = bikecheck::record::read_component::<rerun::components::Text>(
        &rrd,
        "/summary",
        rerun::TextDocument::descriptor_text().component,
    )
    .unwrap();
    let text = text[0].as_str();
    assert!(!text.contains("```"), "{text}");
    let table: Vec<&str> = text.lines().filter(|l| l.starts_with('|')).collect();
    assert_eq!(table.len(), 2 + v2.len(), "{text}");
    for model in ["huang", "astrom", "whipple"] {
        assert!(table[0].contains(model), "{text}");
    }
    assert!(table[1].starts_with("|---:|"), "{text}");
}
