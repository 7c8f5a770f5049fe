//! Faults and hostile targets, end to end through the real binary: a disk that fills during
//! the run, device nodes and FIFOs as outputs, two sweeps on one folder, signals, and seeded
//! kills of `run` and `sweep` at random points (no final-name file is ever partial, a set of
//! outputs is never mixed, and `--resume` completes the same outputs byte for byte).

use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bikecheck"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Wait for `child` at most `limit`; kill it and fail if it is still running (a hang).
fn wait_at_most(mut child: Child, limit: Duration, what: &str) -> Output {
    let start = Instant::now();
    loop {
        if child.try_wait().expect("try_wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().expect("output");
            panic!(
                "{what}: still running after {limit:?} (a hang); stderr: {}",
                text(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Every entry of `dir` (names), sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(Result::ok)
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// The temporary files in `dir` that process `pid` made (`.NAME.HOST-PID-N.bikecheck-tmp...`):
/// those its signal handler must have removed. A SIGKILLed earlier round may leave its own,
/// which the next write of the same output removes.
fn temporaries_of(dir: &Path, pid: u32) -> Vec<String> {
    temporaries(dir)
        .into_iter()
        .filter(|n| n.contains(&format!("-{pid}-")) && n.contains(".bikecheck-tmp"))
        .collect()
}

/// bikecheck's hidden temporary files in `dir` (lock files are not temporaries).
fn temporaries(dir: &Path) -> Vec<String> {
    listing(dir)
        .into_iter()
        .filter(|n| n.starts_with('.') && !n.ends_with(".lock"))
        .collect()
}

/// A small deterministic generator (SplitMix64), so every kill time reproduces from the seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

/// Send `sig` to `child` (SIGTERM = 15, SIGKILL = 9).
fn signal(child: &Child, sig: i32) {
    let _ = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(child.id().to_string())
        .status();
}

// ---------------------------------------------------------------------------------------------
// Checks that a file under its final name is whole

fn json_whole(p: &Path) -> Result<serde_json::Value, String> {
    let b = std::fs::read(p).map_err(|e| e.to_string())?;
    serde_json::from_slice(&b).map_err(|e| format!("{}: torn JSON: {e}", p.display()))
}

/// A CSV is whole when it ends with a newline and every row has the header's field count.
fn csv_whole(p: &Path) -> Result<Vec<Vec<String>>, String> {
    let t = std::fs::read_to_string(p).map_err(|e| e.to_string())?;
    if !t.ends_with('\n') {
        return Err(format!("{}: does not end with a newline", p.display()));
    }
    let rows: Vec<Vec<String>> = t
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    let n = rows.first().map_or(0, Vec::len);
    if let Some((i, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != n) {
        return Err(format!(
            "{}: row {i} has {} fields, the header {n}",
            p.display(),
            r.len()
        ));
    }
    Ok(rows)
}

/// A PNG is whole when it starts with the signature and ends with the IEND chunk.
fn png_whole(p: &Path) -> Result<(), String> {
    let b = std::fs::read(p).map_err(|e| e.to_string())?;
    let sig = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    let iend = [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82];
    if b.len() < 20 || b[..8] != sig || b[b.len() - 12..] != iend {
        return Err(format!("{}: torn PNG ({} bytes)", p.display(), b.len()));
    }
    Ok(())
}

fn rrd_whole(p: &Path) -> Result<(), String> {
    match bikecheck::record::has_valid_footer(p) {
        Ok(true) => Ok(()),
        Ok(false) => Err(format!("{}: no valid footer (torn recording)", p.display())),
        Err(e) => Err(e.to_string()),
    }
}

// ---------------------------------------------------------------------------------------------
// Full disk

/// A small tmpfs, unmounted on drop; `None` (with the reason printed) where it cannot be made.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(tag: &str, size: &str) -> Option<Self> {
        let dir = std::env::temp_dir().join(format!("bikecheck-full-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).ok()?;
        if !is_root() {
            eprintln!("SKIPPED: mounting a small tmpfs needs root");
            return None;
        }
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&dir)
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            eprintln!("SKIPPED: cannot mount a tmpfs here (no CAP_SYS_ADMIN?)");
            let _ = std::fs::remove_dir(&dir);
            return None;
        }
        Some(Self(dir))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir(&self.0);
    }
}

/// Fill the file system of `dir` to the last byte with one file.
fn fill(dir: &Path) {
    use std::io::Write;
    let mut f = std::fs::File::create(dir.join("filler")).unwrap();
    let block = vec![7u8; 4096];
    while f.write_all(&block).is_ok() {}
    let mut one = [7u8; 1];
    while f.write_all(&one).is_ok() {
        one[0] = 7;
    }
}

#[test]
fn a_disk_that_fills_during_the_run_ends_it_with_a_message_naming_the_file() {
    let Some(disk) = SmallDisk::mount("late", "64m") else {
        return;
    };
    let rrd = disk.0.join("o.rrd");
    let json = disk.0.join("o.json");
    // 20 s of the default scene: about 9 MB of recording (estimated high, at about 50 MB), so
    // the free-space check passes; the disk is filled after the check, while the engine runs.
    let child = bin()
        .args(["run", "--duration", "20", "--rrd"])
        .arg(&rrd)
        .arg("--json")
        .arg(&json)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    fill(&disk.0);
    let out = wait_at_most(child, Duration::from_secs(120), "run on a full disk");
    let stderr = text(&out.stderr);
    assert!(
        !out.status.success(),
        "a run on a full disk succeeded: {stderr}"
    );
    assert!(
        stderr.contains("no space left on device") && stderr.contains("o.rrd"),
        "the message must name the file and say the disk is full: {stderr}"
    );
    assert_eq!(
        listing(&disk.0),
        vec!["filler"],
        "a partial output or a temporary remains"
    );
}

#[test]
fn outputs_that_cannot_fit_are_refused_before_the_run() {
    let Some(disk) = SmallDisk::mount("early", "2m") else {
        return;
    };
    let rrd = disk.0.join("long.rrd");
    let out = bin()
        .args(["run", "--duration", "60", "--rrd"])
        .arg(&rrd)
        .output()
        .unwrap();
    let stderr = text(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("--rrd") && stderr.contains("long.rrd") && stderr.contains("free"),
        "{stderr}"
    );
    // Refused before any work: no table on stdout, nothing written.
    assert!(
        out.stdout.is_empty(),
        "the run started: {}",
        text(&out.stdout)
    );
    assert!(listing(&disk.0).is_empty());
}

// ---------------------------------------------------------------------------------------------
// Devices and FIFOs

#[test]
fn device_nodes_are_written_in_place_and_a_full_device_is_an_error() {
    let out = bin()
        .args([
            "run",
            "--duration",
            "0.3",
            "--json",
            "/dev/null",
            "--csv",
            "/dev/null",
            "--rrd",
            "/dev/null",
        ])
        .output()
        .unwrap();
    let null_ok = std::fs::metadata("/dev/null").is_ok_and(|m| m.file_type().is_char_device());
    if !null_ok && is_root() {
        // Put the node back before failing, so the rest of the machine keeps working.
        let _ = std::fs::remove_file("/dev/null");
        let _ = Command::new("mknod")
            .args(["-m", "666", "/dev/null", "c", "1", "3"])
            .status();
    }
    assert!(null_ok, "/dev/null was replaced by a regular file");
    assert!(out.status.success(), "{}", text(&out.stderr));

    let out = bin()
        .args([
            "run",
            "--duration",
            "0.3",
            "--no-rrd",
            "--json",
            "/dev/full",
        ])
        .output()
        .unwrap();
    let stderr = text(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("/dev/full") && stderr.contains("no space left on device"),
        "{stderr}"
    );
    assert!(std::fs::metadata("/dev/full")
        .unwrap()
        .file_type()
        .is_char_device());

    // `-` and /dev/stdout are one stream: refused like two `-`.
    let out = bin()
        .args([
            "run",
            "--duration",
            "0.3",
            "--no-rrd",
            "--json",
            "-",
            "--csv",
            "/dev/stdout",
        ])
        .stdout(Stdio::piped())
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("same stream"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn a_fifo_is_written_through_and_stays_a_fifo() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("SKIPPED: mkfifo is not available");
        return;
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(&fifo).unwrap())
    };
    let out = bin()
        .args(["run", "--duration", "0.3", "--no-rrd", "--json"])
        .arg(&fifo)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let got = reader.join().unwrap();
    let v: serde_json::Value = serde_json::from_str(&got).expect("the JSON came through the FIFO");
    assert!(v.get("engine").is_some());
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
}

// ---------------------------------------------------------------------------------------------
// Sweeps

const SWEEP: &str = r#"
name = "faults"
description = "2 x 2 sweep for the fault tests"
scene = "huang_balance"
models = ["huang", "astrom"]

[set]
duration = 2.0

[axis1]
key = "initial.roll"
unit = "deg"
start = 2.0
stop = 20.0
steps = 2

[axis2]
key = "initial.speed"
start = 3.0
stop = 6.0
steps = 2
"#;

const SWEEP_OUTPUTS: [&str; 6] = [
    "cases.csv",
    "summary.json",
    "sweep.json",
    "huang.png",
    "astrom.png",
    "engine.png",
];

fn sweep_cmd(file: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = bin();
    c.arg("sweep")
        .arg(file)
        .args(["--jobs", "1", "--out"])
        .arg(out)
        .args(extra);
    c
}

#[test]
fn a_second_sweep_on_the_same_folder_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("faults.toml");
    std::fs::write(&file, SWEEP).unwrap();
    let out = dir.path().join("out");
    let first = sweep_cmd(&file, &out, &[])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let lock = out.join(".bikecheck.lock");
    let start = Instant::now();
    while !std::fs::read_to_string(&lock).is_ok_and(|t| t.contains("pid")) {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the first sweep never locked"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let t0 = Instant::now();
    let second = sweep_cmd(&file, &out, &[]).output().unwrap();
    let refused_after = t0.elapsed();
    let first = wait_at_most(first, Duration::from_secs(120), "the first sweep");
    let stderr = text(&second.stderr);
    assert!(!second.status.success(), "the second sweep ran: {stderr}");
    assert!(
        stderr.contains("another bikecheck is writing this folder")
            && stderr.contains(&out.display().to_string()),
        "{stderr}"
    );
    // Refused before running a case (the first sweep's cases take seconds each); it names the
    // holder unless the first one finished in between.
    assert!(!stderr.contains("ran "), "{stderr}");
    println!("refused after {refused_after:?}: {stderr}");
    assert!(first.status.success());
}

#[test]
fn seeded_kills_of_sweep_never_leave_a_torn_file_and_resume_completes_the_same_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("faults.toml");
    std::fs::write(&file, SWEEP).unwrap();
    let reference = dir.path().join("reference");
    let t0 = Instant::now();
    let r = sweep_cmd(&file, &reference, &[]).output().unwrap();
    assert!(r.status.success(), "{}", text(&r.stderr));
    let clean = t0.elapsed().as_secs_f64();

    let out = dir.path().join("killed");
    let mut rng = Rng(0x5eed_0013);
    for round in 0..8 {
        let sig = if round % 2 == 0 { 9 } else { 15 };
        let child = sweep_cmd(&file, &out, &["--resume"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let pid = child.id();
        // Kill anywhere in the first 1.2 clean durations: in cases, in the merge, or after.
        let at = Duration::from_secs_f64(rng.unit() * 1.2 * clean);
        std::thread::sleep(at);
        signal(&child, sig);
        let status = wait_at_most(child, Duration::from_secs(60), "a killed sweep").status;
        if sig == 15 && status.code() == Some(143) {
            for d in [out.clone(), out.join("cases")] {
                assert!(
                    temporaries_of(&d, pid).is_empty(),
                    "SIGTERM left {:?} in {}",
                    temporaries_of(&d, pid),
                    d.display()
                );
            }
        }
        for name in listing(&out.join("cases"))
            .iter()
            .filter(|n| !n.starts_with('.'))
        {
            json_whole(&out.join("cases").join(name))
                .unwrap_or_else(|e| panic!("round {round}, kill at {at:?}: {e}"));
        }
        for name in SWEEP_OUTPUTS {
            let p = out.join(name);
            if !p.exists() {
                continue;
            }
            let r = match name.rsplit('.').next() {
                Some("png") => png_whole(&p),
                Some("csv") => csv_whole(&p).map(|_| ()),
                _ => json_whole(&p).map(|_| ()),
            };
            r.unwrap_or_else(|e| panic!("round {round}, signal {sig} at {at:?}: {e}"));
        }
    }
    let done = sweep_cmd(&file, &out, &["--resume"]).output().unwrap();
    assert!(done.status.success(), "{}", text(&done.stderr));
    for name in SWEEP_OUTPUTS {
        assert_eq!(
            std::fs::read(out.join(name)).unwrap(),
            std::fs::read(reference.join(name)).unwrap(),
            "{name} differs from the clean run's"
        );
    }
    // The finishing run removed what the SIGKILLs left behind.
    assert!(temporaries(&out).is_empty(), "{:?}", temporaries(&out));
    assert!(
        temporaries(&out.join("cases")).is_empty(),
        "{:?}",
        temporaries(&out.join("cases"))
    );
}

// ---------------------------------------------------------------------------------------------
// Runs

#[test]
fn seeded_kills_of_run_never_leave_a_torn_or_mixed_set() {
    let dir = tempfile::tempdir().unwrap();
    let (json, csv, rrd) = (
        dir.path().join("o.json"),
        dir.path().join("o.csv"),
        dir.path().join("o.rrd"),
    );
    let run = |duration: f64| {
        let mut c = bin();
        c.args(["run", "--duration", &duration.to_string(), "--json"])
            .arg(&json)
            .arg("--csv")
            .arg(&csv)
            .arg("--rrd")
            .arg(&rrd)
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        c
    };
    let t0 = Instant::now();
    assert!(run(12.0).status().unwrap().success());
    let clean = t0.elapsed().as_secs_f64();
    let mut rng = Rng(0x5eed_0010);
    let mut survived = 0;
    for round in 0..10 {
        // Each round a different duration, so outputs of two runs cannot pass for one set.
        let duration = 10.0 + round as f64 * 0.5;
        let sig = if round % 2 == 0 { 9 } else { 15 };
        let child = run(duration).spawn().unwrap();
        let pid = child.id();
        let at = Duration::from_secs_f64(rng.unit() * 1.2 * clean);
        std::thread::sleep(at);
        signal(&child, sig);
        let status = wait_at_most(child, Duration::from_secs(60), "a killed run").status;
        if status.success() {
            survived += 1;
        }
        if sig == 15 && status.code() == Some(143) {
            assert!(
                temporaries_of(dir.path(), pid).is_empty(),
                "SIGTERM left {:?}",
                temporaries_of(dir.path(), pid)
            );
        }
        let j = json_whole(&json).unwrap_or_else(|e| panic!("round {round} at {at:?}: {e}"));
        let rows = csv_whole(&csv).unwrap_or_else(|e| panic!("round {round} at {at:?}: {e}"));
        rrd_whole(&rrd).unwrap_or_else(|e| panic!("round {round} at {at:?}: {e}"));
        // One set: the JSON's duration is the CSV's last time.
        let last: f64 = rows.last().unwrap()[0].parse().unwrap();
        let d = j["duration"].as_f64().unwrap();
        assert!(
            (last - d).abs() < 1e-9,
            "round {round}: JSON of a {d} s run beside the CSV of a {last} s run"
        );
    }
    println!("{survived} of 10 runs finished before their signal (clean run {clean:.2} s)");
    // The next run removes the temporaries SIGKILL left.
    assert!(run(1.0).status().unwrap().success());
    assert!(
        temporaries(dir.path()).is_empty(),
        "{:?}",
        temporaries(dir.path())
    );
}

#[test]
fn an_output_equal_to_the_scene_or_to_another_output_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("my.toml");
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/huang_balance.toml"),
    )
    .unwrap();
    std::fs::write(&scene, &shipped).unwrap();
    let out = bin()
        .arg("run")
        .arg(&scene)
        .arg("--json")
        .arg(&scene)
        .arg("--no-rrd")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("is the scene file"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(&scene).unwrap(),
        shipped,
        "the scene was overwritten"
    );
    let x = dir.path().join("x");
    let out = bin()
        .args(["run", "--no-rrd", "--json"])
        .arg(&x)
        .arg("--csv")
        .arg(&x)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("the same file"),
        "{}",
        text(&out.stderr)
    );
    assert!(out.stdout.is_empty() && !x.exists());
}
