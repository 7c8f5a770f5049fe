//! The README's shell examples, executed as written: every line of a ```sh block that calls
//! `bikecheck` (or `cargo run --release [-- ARGS]`, which is `bikecheck [ARGS]`) runs through
//! `bash -o pipefail -c` in one fresh folder, in README order, with the built binary first on
//! the PATH. A few get a smaller grid or duration appended (`SMALLER`); the lines that need a
//! cluster or a file of the reader's own are listed in `SKIPPED` with the reason. A new
//! example that is in neither list and fails, or a listed line that is no longer in the
//! README, fails this test.

use std::path::Path;
use std::process::Command;

/// README lines run with extra arguments appended to the `bikecheck` command (before any
/// pipe), to keep the test short: (line, extra arguments, why).
const SMALLER: &[(&str, &str, &str)] = &[
    (
        "bikecheck sweep small_angle_map",
        "--shard 1/520",
        "2 of its 1040 cases (a shard writes case files only)",
    ),
    (
        "bikecheck stability --plot stability.png",
        "--speeds 5:5:1",
        "one speed instead of 25 (60-80 s)",
    ),
];

/// README lines not run: (line prefix, why).
const SKIPPED: &[(&str, &str)] = &[
    (
        "bikecheck sweep small_angle_map.toml --out /shared/sam",
        "a Slurm job script (needs $SLURM_* and a shared folder)",
    ),
    (
        "bikecheck merge sam",
        "merges the 4 shards of the GNU parallel line before it, the whole 1040-case sweep \
         (156 s); merging is tested in tests/sweep.rs",
    ),
];

/// A sweep file for the README's `my_sweep.toml` examples: 2 short cases.
const MY_SWEEP: &str = r#"
name = "my_sweep"
scene = "huang_balance"
models = ["astrom", "whipple"]
[set]
duration = 0.5
[axis1]
key = "initial.roll"
unit = "deg"
start = 1.0
stop = 2.0
steps = 2
"#;

/// The example command lines of the README's ```sh blocks, comments dropped, with `cargo run
/// --release [--]` read as `bikecheck`.
fn examples(readme: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_sh = false;
    for line in readme.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            in_sh = t == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        let t = match t.find("  #") {
            Some(i) => t[..i].trim_end(),
            None => t,
        };
        let t = if let Some(rest) = t.strip_prefix("cargo run --release") {
            format!("bikecheck{}", rest.strip_prefix(" --").unwrap_or(rest))
        } else {
            t.to_string()
        };
        if t == "bikecheck" || t.starts_with("bikecheck ") {
            out.push(t);
        }
    }
    out
}

fn python_has_mujoco() -> bool {
    let python = std::env::var("BIKECHECK_PYTHON").unwrap_or_else(|_| "python3".into());
    Command::new(python)
        .args(["-c", "import mujoco"])
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn the_readmes_examples_run_as_written() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let lines = examples(&readme);
    assert!(lines.len() >= 15, "too few examples found: {lines:?}");
    for (l, _, _) in SMALLER {
        assert!(
            lines.iter().any(|x| x == l),
            "SMALLER names a line the README lacks: {l}"
        );
    }
    for (l, _) in SKIPPED {
        assert!(
            lines.iter().any(|x| x.starts_with(l)),
            "SKIPPED names a line the README lacks: {l}"
        );
    }
    let bin = Path::new(env!("CARGO_BIN_EXE_bikecheck"));
    let path = format!(
        "{}:{}",
        bin.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("my_sweep.toml"), MY_SWEEP).unwrap();
    let mujoco = python_has_mujoco();
    let mut ran = 0;
    for line in &lines {
        if let Some((_, why)) = SKIPPED.iter().find(|(l, _)| line.starts_with(l)) {
            eprintln!("skipped: {line} ({why})");
            continue;
        }
        if line.contains("import mujoco") && !mujoco {
            eprintln!("skipped: {line} (no python3 with mujoco here; `pip install mujoco`)");
            continue;
        }
        let command = match SMALLER.iter().find(|(l, _, _)| l == line) {
            Some((_, extra, why)) => {
                eprintln!("smaller: {line} + {extra} ({why})");
                match line.find(" | ") {
                    Some(i) => format!("{} {extra}{}", &line[..i], &line[i..]),
                    None => format!("{line} {extra}"),
                }
            }
            None => line.clone(),
        };
        let t0 = std::time::Instant::now();
        let o = Command::new("bash")
            .args(["-o", "pipefail", "-c", &command])
            .current_dir(dir.path())
            .env("PATH", &path)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "README example failed: {command}\nstdout:\n{}\nstderr:\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        eprintln!("ran: {command} ({:.1} s)", t0.elapsed().as_secs_f64());
        ran += 1;
    }
    assert!(ran >= 12, "only {ran} examples ran");
    // What the examples say they write is there.
    for f in [
        "bikecheck-huang_balance.rrd",
        "CountersteerBenchmark.txt",
        "eigen.png",
        "balance.csv",
        "stability.png",
        "runs/my/summary.json",
    ] {
        assert!(dir.path().join(f).is_file(), "{f} not written");
    }
}

#[test]
fn the_readme_says_how_to_get_the_command_before_using_it() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let install = readme
        .find("cargo install --path .")
        .expect("an install line");
    // The first example line (in a ```sh block) that calls `bikecheck` itself, not cargo.
    let mut in_sh = false;
    let mut offset = 0;
    let mut first_use = None;
    for line in readme.split_inclusive('\n') {
        let t = line.trim();
        if t.starts_with("```") {
            in_sh = t == "```sh";
        } else if in_sh && t.starts_with("bikecheck") && first_use.is_none() {
            first_use = Some(offset);
        }
        offset += line.len();
    }
    let first_use = first_use.expect("an example");
    assert!(
        install < first_use,
        "the install line comes after the first example"
    );
    assert!(
        readme.contains("cargo run --release -- "),
        "no cargo run -- form"
    );
}
