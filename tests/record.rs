//! Recording a run: decode what was written with rerun's own decoder, and check that failures
//! never leave a file behind.

use bikecheck::record::{
    self, check_output_path, demo, entity_row_counts, has_valid_footer, read_rrd, RecordError,
    RecordSettings,
};
use std::path::Path;

fn files_in(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_run_is_recorded_with_every_entity_and_row() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    // 2 s at 20 ms: 101 samples, two ghosts.
    let trace = demo::circle_run(2.0, 0.02, &["huang", "astrom"]);
    let n = trace.time.len();
    assert_eq!(n, 101);

    check_output_path(&path).unwrap();
    let summary = record::record(&trace, &RecordSettings::file(&path)).unwrap();
    assert_eq!(summary.samples, n);
    assert_eq!(summary.file.as_deref(), Some(path.as_path()));
    assert_eq!(
        summary.file_bytes,
        Some(std::fs::metadata(&path).unwrap().len())
    );
    assert!(summary.notes.is_empty(), "{:?}", summary.notes);
    // Only the recording: the temporary file was renamed, nothing else is left.
    assert_eq!(files_in(dir.path()), vec!["run.rrd".to_owned()]);

    assert!(has_valid_footer(&path).unwrap());
    let rrd = read_rrd(&path).unwrap();
    assert!(rrd.has_footer, "rerun's decoder found no footer");
    assert!(rrd.blueprint_messages > 0, "no blueprint sent");
    assert!(rrd.timelines.contains("sim_time"), "{:?}", rrd.timelines);

    let rows = |p: &str| {
        rrd.entities
            .get(p)
            .copied()
            .unwrap_or_else(|| panic!("missing {p}"))
    };
    // Every plot series: one temporal row per sample plus its static style.
    for s in &trace.plots {
        let r = rows(&format!("/{}", s.path));
        assert_eq!((r.temporal, r.static_rows), (n, 1), "{}", s.path);
    }
    // Every body of the engine moves once per sample; a ghost's two frames do, and its wheels
    // ride on them (the models have no wheel angle) with one static transform each.
    for base in ["engine", "ghost/huang", "ghost/astrom"] {
        let ghost = base != "engine";
        for body in ["rear_frame", "front_frame", "rear_wheel", "front_wheel"] {
            let path = format!("/world/{base}/{body}");
            if !ghost || body.ends_with("frame") {
                assert_eq!(rows(&path).temporal, n, "{path}");
            } else {
                assert!(!rrd.entities.contains_key(&path), "{path} should not exist");
            }
        }
        let (rear_wheel, front_wheel) = if ghost {
            ("rear_frame/rear_wheel", "front_frame/front_wheel")
        } else {
            ("rear_wheel", "front_wheel")
        };
        // Shapes are static, logged once.
        for shape in [
            format!("{rear_wheel}/wheel"),
            format!("{front_wheel}/wheel"),
            "rear_frame/rider".into(),
        ] {
            assert_eq!(
                rows(&format!("/world/{base}/{shape}")).static_rows,
                1,
                "{base}/{shape}"
            );
        }
        if ghost {
            assert_eq!(rows(&format!("/world/{base}/{rear_wheel}")).static_rows, 1);
        }
    }
    for p in [
        "/world/engine/mass_centre",
        "/world/engine/contact/rear",
        "/world/engine/contact/front",
    ] {
        assert_eq!(rows(p).temporal, n, "{p}");
    }
    assert_eq!(rows("/world/engine/track/rear/recent").temporal, n);
    assert!(rows("/world/engine/track/rear/past").temporal > 0);
    assert_eq!(rows("/world/ground").static_rows, 1);
    // Log: scene, settings, three events, summary.
    assert_eq!(rows("/log").temporal, 6);
    for d in ["/doc/scene", "/doc/settings", "/doc/summary"] {
        assert_eq!(rows(d).static_rows, 1, "{d}");
    }
    // The simple helper agrees.
    let counts = entity_row_counts(&path).unwrap();
    assert_eq!(counts["/plot/roll/engine"], n + 1);
}

#[test]
fn logging_every_nth_sample_keeps_the_last() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("every.rrd");
    let trace = demo::circle_run(1.0, 0.01, &["huang"]);
    let settings = RecordSettings {
        every: 10,
        ..RecordSettings::file(&path)
    };
    let summary = record::record(&trace, &settings).unwrap();
    assert_eq!(summary.samples, 11);
    let counts = entity_row_counts(&path).unwrap();
    assert_eq!(counts["/plot/roll/huang"], 11 + 1);
}

#[test]
fn an_unwritable_path_fails_before_writing_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no/such/dir/run.rrd");
    let e = check_output_path(&missing).unwrap_err();
    assert!(matches!(e, RecordError::OutputPath { .. }), "{e}");
    assert!(e.to_string().contains("does not exist"), "{e}");
    // A directory is not a file name.
    assert!(check_output_path(dir.path()).is_err());
    // record() refuses too, and leaves nothing.
    let trace = demo::circle_run(0.2, 0.02, &[]);
    assert!(record::record(&trace, &RecordSettings::file(&missing)).is_err());
    assert_eq!(files_in(dir.path()), Vec::<String>::new());

    // A read-only directory (skipped as root, who can write anywhere).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        let ro = dir.path().join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        let probe = ro.join("x");
        let writable = std::fs::File::create(&probe).is_ok();
        let _ = std::fs::remove_file(&probe);
        if !writable {
            assert!(check_output_path(&ro.join("run.rrd")).is_err());
            assert_eq!(files_in(&ro), Vec::<String>::new());
        }
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
}

#[test]
fn an_error_mid_recording_leaves_no_partial_file_and_does_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.rrd");
    let mut trace = demo::circle_run(1.0, 0.02, &["huang"]);
    // The last series is too long (a short one is a model that stopped early, and is
    // recorded): the 3D scene and the other plots are already in the stream when it is reached.
    trace.plots.last_mut().unwrap().values.push(0.0);
    let e = record::record(&trace, &RecordSettings::file(&path)).unwrap_err();
    assert!(
        matches!(
            e,
            RecordError::LengthMismatch {
                expected: 51,
                got: 52,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(files_in(dir.path()), Vec::<String>::new());

    // An existing good recording is not clobbered by a failing one.
    let good = demo::circle_run(0.2, 0.02, &[]);
    record::record(&good, &RecordSettings::file(&path)).unwrap();
    let before = std::fs::read(&path).unwrap();
    assert!(record::record(&trace, &RecordSettings::file(&path)).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(files_in(dir.path()), vec!["bad.rrd".to_owned()]);
}

#[test]
fn malformed_traces_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.rrd");
    let base = demo::circle_run(0.2, 0.02, &["huang"]);
    let settings = RecordSettings::file(&path);

    let mut t = base.clone();
    t.time[3] = f64::NAN;
    assert!(matches!(
        record::record(&t, &settings),
        Err(RecordError::BadTime { index: 3, .. })
    ));
    let mut t = base.clone();
    t.time.swap(2, 3);
    assert!(matches!(
        record::record(&t, &settings),
        Err(RecordError::BadTime { .. })
    ));
    let mut t = base.clone();
    let extra = t.ghost_poses[0].1[0];
    t.ghost_poses[0].1.push(extra);
    assert!(matches!(
        record::record(&t, &settings),
        Err(RecordError::LengthMismatch { .. })
    ));
    let mut t = base.clone();
    t.plots[1].path = t.plots[0].path.clone();
    assert!(matches!(
        record::record(&t, &settings),
        Err(RecordError::BadPath { .. })
    ));
    let mut t = base.clone();
    t.plots[0].path = "plot/roll/bad path[".into();
    assert!(matches!(
        record::record(&t, &settings),
        Err(RecordError::BadPath { .. })
    ));
    assert_eq!(files_in(dir.path()), Vec::<String>::new());

    // Not errors: a blown-up run (non-finite poses) is recorded with a note, an empty run and
    // an analytic-only run (no engine poses) are recorded.
    let mut t = base.clone();
    let i = t.engine_poses.len() / 2;
    t.engine_poses[i].rear_frame.translation.vector.x = f64::NAN;
    t.mass_centre[i][0] = f64::INFINITY;
    t.plots[0].values[i] = f64::NAN;
    let s = record::record(&t, &settings).unwrap();
    assert_eq!(s.notes.len(), 1, "{:?}", s.notes);
    assert!(has_valid_footer(&path).unwrap());

    let mut t = base.clone();
    t.time.clear();
    t.engine_poses.clear();
    t.mass_centre.clear();
    t.ghost_poses.clear();
    t.plots.clear();
    record::record(&t, &settings).unwrap();
    assert!(has_valid_footer(&path).unwrap());

    let mut t = base.clone();
    t.engine_poses.clear();
    t.mass_centre.clear();
    t.ghost_poses
        .push(("odd / name".into(), base.engine_poses.clone()));
    record::record(&t, &settings).unwrap();
    assert!(read_rrd(&path)
        .unwrap()
        .entities
        .keys()
        .any(|k| k.starts_with("/world/ghost/odd")));
}

#[test]
fn spawn_without_a_viewer_on_path_says_how_to_install_one() {
    let hint = |msg: &str| {
        msg.contains("pip install rerun-sdk==0.36.*") && msg.contains("cargo install rerun-cli")
    };
    // The command in a child process whose PATH holds no viewer, whatever this machine has
    // installed (PATH is process-wide, so this process's own is left alone): refused before
    // any work, with the way to install one, and nothing written.
    let empty = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_bikecheck"))
        .args(["run", "--spawn", "--duration", "0.1"])
        .current_dir(empty.path())
        .env("PATH", empty.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && hint(&stderr), "{stderr}");
    assert_eq!(files_in(empty.path()), Vec::<String>::new());
    // In this process, with the PATH it has: the library call itself where no viewer is on
    // it; where one is, spawning it from a test would open a window, so only the sink check
    // that must find it runs, and the test says so.
    let viewer = std::env::var_os("PATH").and_then(|p| {
        std::env::split_paths(&p)
            .map(|d| d.join("rerun"))
            .find(|f| f.is_file())
    });
    match viewer {
        Some(path) => {
            eprintln!(
                "in-process spawn not tried: a viewer is on PATH ({}); checked that the sink \
                 check finds it instead",
                path.display()
            );
            record::check_sink(&record::Sink::Spawn).expect("the viewer on PATH is found");
        }
        None => {
            let trace = demo::circle_run(0.1, 0.02, &[]);
            let e = record::record(&trace, &RecordSettings::new(record::Sink::Spawn)).unwrap_err();
            assert!(hint(&e.to_string()), "{e}");
            let e = record::check_sink(&record::Sink::Spawn).unwrap_err();
            assert!(hint(&e.to_string()), "{e}");
        }
    }
}

/// Writes a sample recording for looking at it: `SAMPLE_RRD=/tmp/x.rrd cargo test --release
/// --test record -- --ignored write_sample`. A tool, not evidence (the same recording path is
/// tested by `a_run_is_recorded_with_every_entity_and_row` in a temporary folder): ignored
/// because it writes a file outside the tests' temporary folders for a person to open, not
/// because of its cost. It still checks what it wrote.
#[test]
#[ignore]
fn write_sample() {
    let path = std::env::var("SAMPLE_RRD").unwrap_or_else(|_| "/tmp/bikecheck-sample.rrd".into());
    let trace = demo::circle_run(10.0, 0.01, &["huang", "astrom", "whipple"]);
    let s = record::record(&trace, &RecordSettings::file(&path)).unwrap();
    println!("{path}: {:?} bytes in {:?}", s.file_bytes, s.elapsed);
    assert_eq!(s.samples, 1001);
    assert_eq!(s.file_bytes, Some(std::fs::metadata(&path).unwrap().len()));
    assert!(has_valid_footer(Path::new(&path)).unwrap());
}

/// Streams to a viewer that is already running: `VIEWER_URL=127.0.0.1:9877 cargo test
/// --release --test record -- --ignored connect_to_a_running_viewer` (start one with
/// `rerun --headless --port 9877`). Ignored because it needs that viewer, which the test
/// suite cannot assume installed; `connect_without_a_viewer_fails_fast_with_a_hint` covers
/// the other side.
#[test]
#[ignore]
fn connect_to_a_running_viewer() {
    let url = std::env::var("VIEWER_URL").unwrap_or_default();
    let trace = demo::circle_run(2.0, 0.01, &["huang"]);
    let s = record::record(&trace, &RecordSettings::new(record::Sink::Connect(url))).unwrap();
    assert_eq!(s.samples, 201);
}

#[test]
fn connect_without_a_viewer_fails_fast_with_a_hint() {
    // Port 9 (discard) is essentially never a Rerun viewer; nothing listens on it here.
    let trace = demo::circle_run(0.1, 0.02, &[]);
    let t0 = std::time::Instant::now();
    let e = record::record(
        &trace,
        &RecordSettings::new(record::Sink::Connect("127.0.0.1:9".into())),
    )
    .unwrap_err();
    assert!(t0.elapsed().as_secs() < 10, "took {:?}", t0.elapsed());
    let msg = e.to_string();
    assert!(
        matches!(e, RecordError::Viewer(_)) && msg.contains("pip install rerun-sdk==0.36.*"),
        "{msg}"
    );
}
