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

/// What a recording's time-series views show, read back from the file with rerun's own
/// decoder: each view's legend corner, value-axis range and series, and each series' colour,
/// legend name and samples.
#[derive(Debug, Default)]
struct PlotsInFile {
    /// Views by id.
    views: std::collections::BTreeMap<String, PlotViewInFile>,
    /// Plot series by entity path.
    series: std::collections::BTreeMap<String, SeriesInFile>,
}

#[derive(Debug, Default)]
struct PlotViewInFile {
    class: String,
    origin: String,
    queries: Vec<String>,
    corner: Option<rerun::blueprint::components::Corner2D>,
    range: Option<[f64; 2]>,
}

#[derive(Debug, Default)]
struct SeriesInFile {
    colour: Option<[u8; 3]>,
    name: String,
    samples: Vec<(f64, f64)>,
}

impl PlotViewInFile {
    /// Whether `entity` is in the view: its queries are entity paths, `+ path`, `- path` or
    /// `path/**` subtrees, `$origin` standing for the view's origin.
    fn contains(&self, entity: &str) -> bool {
        let origin = format!("/{}", self.origin.trim_start_matches('/'));
        let matches = |q: &str| match q.replace("$origin", &origin).strip_suffix("/**") {
            Some(root) => entity == root || entity.starts_with(&format!("{root}/")),
            None => entity == q,
        };
        let mut inside = false;
        for q in &self.queries {
            let q = q.trim();
            if let Some(q) = q.strip_prefix('-') {
                if matches(q.trim()) {
                    return false;
                }
            } else if matches(q.trim_start_matches('+').trim()) {
                inside = true;
            }
        }
        inside
    }
}

fn plots_in_file(path: &Path) -> PlotsInFile {
    use rerun::blueprint::components::{Corner2D, QueryExpression, ViewClass, ViewOrigin};
    use rerun::components::{Color, Name, Range1D, Scalar};
    use rerun::external::re_log_encoding::DecoderApp;
    use rerun::external::re_sdk_types::blueprint::archetypes::{
        PlotLegend, ScalarAxis, ViewBlueprint, ViewContents,
    };
    use rerun::log::{Chunk, LogMsg};
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut out = PlotsInFile::default();
    for msg in DecoderApp::decode_eager(file).unwrap() {
        let LogMsg::ArrowMsg(store, arrow) = msg.unwrap() else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        let entity = chunk.entity_path().to_string();
        if store.kind() == rerun::StoreKind::Blueprint {
            // `/view/<id>` holds the view, `/view/<id>/<Archetype>` its properties.
            let parts: Vec<&str> = entity.trim_start_matches('/').split('/').collect();
            if parts.first() != Some(&"view") || parts.len() < 2 {
                continue;
            }
            let view = out.views.entry(parts[1].to_owned()).or_default();
            match parts.get(2).copied() {
                None => {
                    let d = ViewBlueprint::descriptor_class_identifier().component;
                    for c in chunk.iter_component::<ViewClass>(d) {
                        if let Some(c) = c.first() {
                            view.class = c.as_str().to_owned();
                        }
                    }
                    let d = ViewBlueprint::descriptor_space_origin().component;
                    for o in chunk.iter_component::<ViewOrigin>(d) {
                        if let Some(o) = o.first() {
                            view.origin = o.0 .0.to_string();
                        }
                    }
                }
                Some("ViewContents") => {
                    let d = ViewContents::descriptor_query().component;
                    for q in chunk.iter_component::<QueryExpression>(d) {
                        view.queries = q.iter().map(|q| q.as_str().to_owned()).collect();
                    }
                }
                Some("PlotLegend") => {
                    let d = PlotLegend::descriptor_corner().component;
                    for c in chunk.iter_component::<Corner2D>(d) {
                        view.corner = c.first().copied();
                    }
                }
                Some("ScalarAxis") => {
                    let d = ScalarAxis::descriptor_range().component;
                    for r in chunk.iter_component::<Range1D>(d) {
                        view.range = r.first().map(|r| [r.start(), r.end()]);
                    }
                }
                _ => {}
            }
            continue;
        }
        if !entity.starts_with("/plot/") {
            continue;
        }
        let series = out.series.entry(entity).or_default();
        let colours =
            chunk.iter_component::<Color>(rerun::SeriesLines::descriptor_colors().component);
        for c in colours {
            if let Some(c) = c.first() {
                let [r, g, b, _] = c.to_array();
                series.colour = Some([r, g, b]);
            }
        }
        for n in chunk.iter_component::<Name>(rerun::SeriesLines::descriptor_names().component) {
            if let Some(n) = n.first() {
                series.name = n.as_str().to_owned();
            }
        }
        if let Some(times) = chunk
            .timelines()
            .get(&rerun::TimelineName::from("sim_time"))
        {
            let d = rerun::Scalars::descriptor_scalars().component;
            for (t, v) in times
                .times_raw()
                .iter()
                .zip(chunk.iter_component::<Scalar>(d))
            {
                if let Some(v) = v.first() {
                    series.samples.push((*t as f64 * 1e-9, v.0 .0));
                }
            }
        }
    }
    out
}

/// The "redmean" colour distance (written out here rather than taken from the recorder, so
/// that the check does not lean on the code it checks).
fn redmean(a: [u8; 3], b: [u8; 3]) -> f64 {
    let [ar, ag, ab] = a.map(f64::from);
    let [br, bg, bb] = b.map(f64::from);
    let r = 0.5 * (ar + br);
    let (dr, dg, db) = (ar - br, ag - bg, ab - bb);
    ((2.0 + r / 256.0) * dr * dr + 4.0 * dg * dg + (2.0 + (255.0 - r) / 256.0) * db * db).sqrt()
}

/// Every plot of the recording at `path` of `trace` can be read: each series is in exactly
/// one time-series view, a view holds one unit only, its legend sits in a right-hand corner
/// and leaves the later half of the plot's value range on its side free of data (what a
/// legend covers there), and no two of its lines look alike.
fn assert_plots_readable(path: &Path, trace: &bikecheck::trace::RunTrace) {
    use rerun::blueprint::components::Corner2D;
    let file = plots_in_file(path);
    let views: Vec<(&String, &PlotViewInFile)> = file
        .views
        .iter()
        .filter(|(_, v)| v.class == "TimeSeries")
        .collect();
    assert!(!views.is_empty(), "no time-series view in {path:?}");
    for s in &trace.plots {
        let entity = format!("/{}", s.path.trim_start_matches('/'));
        let n = views.iter().filter(|(_, v)| v.contains(&entity)).count();
        assert_eq!(n, 1, "{entity} is in {n} time-series views");
    }
    let t_end = trace.time.last().copied().unwrap_or(0.0);
    let t_mid = 0.5 * (trace.time.first().copied().unwrap_or(0.0) + t_end);
    for (id, v) in views {
        let series: Vec<(&String, &SeriesInFile)> =
            file.series.iter().filter(|(e, _)| v.contains(e)).collect();
        let what = format!("view {id} {:?}", v.queries);
        assert!(!series.is_empty(), "{what} shows nothing");
        let units: std::collections::BTreeSet<&str> = series
            .iter()
            .map(|(_, s)| s.name.rsplit_once('[').map_or("", |(_, u)| u))
            .collect();
        assert_eq!(units.len(), 1, "{what} mixes units {units:?}");

        let corner = v
            .corner
            .unwrap_or_else(|| panic!("{what} has no legend corner"));
        assert!(
            matches!(corner, Corner2D::RightTop | Corner2D::RightBottom),
            "{what}: legend at {corner:?}, over the start where the series part"
        );
        let values = || {
            series
                .iter()
                .flat_map(|(_, s)| s.samples.iter())
                .filter(|(_, x)| x.is_finite())
        };
        let [lo, hi] = v.range.unwrap_or_else(|| {
            values().fold([f64::INFINITY, f64::NEG_INFINITY], |[a, b], (_, x)| {
                [a.min(*x), b.max(*x)]
            })
        });
        let mid = 0.5 * (lo + hi);
        let hidden: Vec<(f64, f64)> = values()
            .filter(|(t, x)| {
                *t >= t_mid
                    && match corner {
                        Corner2D::RightTop => *x > mid,
                        _ => *x < mid,
                    }
            })
            .copied()
            .collect();
        assert!(
            hidden.is_empty() || !(hi > lo),
            "{what}: legend at {corner:?} over {} samples, e.g. {:?} (axis {lo}..{hi})",
            hidden.len(),
            &hidden[..hidden.len().min(3)]
        );

        for (i, (a, sa)) in series.iter().enumerate() {
            for (b, sb) in &series[i + 1..] {
                let (ca, cb) = (sa.colour.unwrap(), sb.colour.unwrap());
                assert!(
                    redmean(ca, cb) >= 90.0,
                    "{what}: {a} {ca:?} and {b} {cb:?} look alike (distance {:.0})",
                    redmean(ca, cb)
                );
            }
        }
    }
}

#[test]
fn the_default_runs_plots_have_free_legends_and_distinct_lines() {
    // The default scene as `bikecheck run` records it: engine, five models, errors against
    // the engine (each model's roll and yaw), the engine's own errors, contact forces and
    // slips, Huang's residuals.
    let scene = bikecheck::scene::LoadedScene::embedded("huang_balance")
        .unwrap()
        .unwrap();
    let out = bikecheck::run::run(&scene, &bikecheck::run::RunOptions::default()).unwrap();
    let trace = bikecheck::report::to_trace(&out);
    assert!(
        trace.plots.iter().any(|s| s.path == "plot/error/huang/yaw"),
        "the default run has no yaw errors any more: pick a run that has"
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    record::record(&trace, &RecordSettings::file(&path)).unwrap();
    assert_plots_readable(&path, &trace);

    // The demo's plots too: two series of one source in a plot, a group of its own per path.
    let trace = demo::circle_run(4.0, 0.02, &["huang", "astrom", "whipple"]);
    record::record(&trace, &RecordSettings::file(&path)).unwrap();
    assert_plots_readable(&path, &trace);
}

/// The state of each side panel a recording's blueprint sets (`blueprint_panel`,
/// `selection_panel`, `time_panel`), read back from the file.
fn panel_states(
    path: &Path,
) -> std::collections::BTreeMap<String, rerun::blueprint::components::PanelState> {
    use rerun::blueprint::components::PanelState;
    use rerun::external::re_log_encoding::DecoderApp;
    use rerun::external::re_sdk_types::blueprint::archetypes::{
        PanelBlueprint, TimePanelBlueprint,
    };
    use rerun::log::{Chunk, LogMsg};
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut out = std::collections::BTreeMap::new();
    for msg in DecoderApp::decode_eager(file).unwrap() {
        let LogMsg::ArrowMsg(store, arrow) = msg.unwrap() else {
            continue;
        };
        if store.kind() != rerun::StoreKind::Blueprint {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        let entity = chunk.entity_path().to_string();
        for d in [
            PanelBlueprint::descriptor_state(),
            TimePanelBlueprint::descriptor_state(),
        ] {
            for s in chunk.iter_component::<PanelState>(d.component) {
                if let Some(s) = s.first() {
                    out.insert(entity.trim_start_matches('/').to_owned(), *s);
                }
            }
        }
    }
    out
}

#[test]
fn a_still_recording_opens_on_its_views_alone() {
    // A sweep's or a stability study's recording (`send_layout`): nothing in it is on a
    // timeline, so the time panel would show an empty `log_time`, and the side panels took a
    // third of the window beside the maps.
    use rerun::blueprint::components::PanelState;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("still.rrd");
    record::record_file_with(&path, "still", |rec| {
        rec.log_static("doc", &rerun::TextDocument::new("a map"))?;
        record::send_layout(rec, rerun::blueprint::TextDocumentView::new("Doc"))
    })
    .unwrap();
    let states = panel_states(&path);
    assert_eq!(
        states.get("blueprint_panel"),
        Some(&PanelState::Collapsed),
        "{states:?}"
    );
    assert_eq!(
        states.get("selection_panel"),
        Some(&PanelState::Collapsed),
        "{states:?}"
    );
    assert_eq!(
        states.get("time_panel"),
        Some(&PanelState::Hidden),
        "{states:?}"
    );
}
