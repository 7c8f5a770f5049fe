//! `bikecheck`: the command-line layer. Parsing and printing only; the work is in the library.

use anyhow::{Context, Result};
use bikecheck::analytic::whipple::EigenReport;
use bikecheck::bicycle::presets;
use bikecheck::record::{self, RecordSettings, Sink};
use bikecheck::run::{self, RunOptions};
use bikecheck::scene::{self, LoadedScene};
use bikecheck::{plot, report};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

const LONG_ABOUT: &str = "\
bikecheck cross-checks analytic bicycle-balance models (Huang's Newton-Euler model, Astrom's
second-order roll model, the Meijaard 2007 linear Whipple benchmark) against a rapier3d
multibody bicycle rolling on the ground through real contact, from one scene file, and records
everything as a Rerun trace.

With no subcommand it runs the embedded default scene (huang_balance) and writes
bikecheck-huang_balance.rrd in the current folder.

Conventions: SI units, angles in radians, world frame x forward / y left / z up. Signs are the
benchmark's: roll > 0 leans right, steer > 0 steers right, yaw > 0 turns right.";

#[derive(Parser)]
#[command(name = "bikecheck", version, about = "Cross-check analytic bicycle models against a rigid-body engine", long_about = LONG_ABOUT)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene: engine and analytic models side by side, report, CSV/JSON, Rerun trace.
    Run(RunArgs),
    /// Eigenvalues of the linear Whipple model against speed, weave and capsize speeds.
    Eigen {
        /// Preset name (benchmark, huang, tms), a BicycleParameters *Benchmark.txt file, or
        /// `scene:NAME|FILE.toml` for the bicycle of a scene with its overrides.
        #[arg(long, default_value = "benchmark")]
        bicycle: String,
        /// Speeds START:STOP:STEP in m/s (inclusive).
        #[arg(long, default_value = "0:10:0.01")]
        speeds: String,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
        /// Write a root-locus PNG (real and imaginary parts against speed).
        #[arg(long, value_name = "FILE.png")]
        plot: Option<PathBuf>,
    },
    /// The bicycle's 25 parameters and every derived quantity (each model's reduction).
    Bicycle {
        /// Preset name (benchmark, huang, tms), a BicycleParameters *Benchmark.txt file, or
        /// `scene:NAME|FILE.toml` for the bicycle of a scene with its overrides.
        #[arg(long, default_value = "benchmark")]
        bicycle: String,
        /// Print JSON: `bicycle` (name), `parameters` by Meijaard key (`IHxx`, `IRyy`, ...),
        /// `warnings`, `ignored` (a file's unused keys) and the derived quantities.
        #[arg(long)]
        json: bool,
        /// Write the bicycle as a BicycleParameters `*Benchmark.txt` file (`-` = stdout).
        #[arg(long, value_name = "FILE.txt")]
        export_benchmark: Option<PathBuf>,
        /// Write the bicycle as a MuJoCo MJCF model of the same four bodies (`-` = stdout).
        #[arg(long, value_name = "FILE.xml")]
        export_mjcf: Option<PathBuf>,
        /// With --export-mjcf: add a keyframe `rolling`, upright at this forward speed, m/s.
        #[arg(long, value_name = "V", requires = "export_mjcf")]
        mjcf_speed: Option<f64>,
    },
    /// List the embedded scenes with a one-line description each.
    Scenes,
    /// Engine self-stability: eigenvalues identified from engine runs and the engine's weave
    /// and capsize speeds, beside the linear Whipple model's.
    Stability(bikecheck::stability::StabilityArgs),
    /// Run a scene over a grid of one or two of its fields; map where each model holds.
    Sweep(bikecheck::sweep::SweepArgs),
    /// Combine the output folders of a sharded sweep into its outputs.
    Merge(bikecheck::sweep::MergeArgs),
}

#[derive(clap::Args, Default)]
struct RunArgs {
    /// Scene file (TOML), or the name of an embedded scene (see `bikecheck scenes`).
    /// Default: the embedded huang_balance.
    scene: Option<String>,
    /// Rerun recording to write (default: bikecheck-<scene>.rrd in the current folder).
    #[arg(long, value_name = "FILE")]
    rrd: Option<PathBuf>,
    /// Do not write a recording.
    #[arg(long, conflicts_with_all = ["rrd", "spawn", "connect"])]
    no_rrd: bool,
    /// Write the time series as CSV (one row per logged sample).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write the summary as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Open the Rerun viewer (needs `rerun` on PATH) and send the recording to it.
    #[arg(long, conflicts_with = "connect")]
    spawn: bool,
    /// Stream the recording to a running viewer (default rerun's localhost address).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "")]
    connect: Option<String>,
    /// Override the scene's duration, s.
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Override the scene's time step, s.
    #[arg(long, value_name = "S")]
    dt: Option<f64>,
    /// Override how the models are driven: `replay` (fed the engine's measured steer) or
    /// `closed_loop` (the scene's steer law on each model's own state).
    #[arg(long, value_enum)]
    drive: Option<bikecheck::scene::DriveMode>,
    /// With replay: restart each model from the engine's state every S seconds (a prediction
    /// over that horizon; an open-loop unstable bicycle amplifies any mismatch by e^(s t)).
    #[arg(long, value_name = "S")]
    replay_horizon: Option<f64>,
    /// What the model errors are measured against: `engine` (default: model error plus the
    /// engine's own error) or `whipple_nonlinear` (the exact nonlinear model: the small-angle
    /// approximation's error alone). Overrides the scene's `[models] reference`. The engine's
    /// own error against whipple_nonlinear is printed first either way.
    #[arg(long, value_enum)]
    reference: Option<bikecheck::scene::Reference>,
    /// Run the analytic models only (no engine), each in closed loop.
    #[arg(long)]
    analytic_only: bool,
}

fn parse_speeds(s: &str) -> Result<Vec<f64>> {
    bikecheck::range::parse_speed_range(s, 0.0, 10_000_000, "0:10:0.01").map_err(anyhow::Error::msg)
}

fn cmd_eigen(bicycle: &str, speeds: &str, json: bool, plot_path: Option<PathBuf>) -> Result<()> {
    let b = bikecheck::scene::resolve_bicycle_spec(bicycle)?;
    let speeds = parse_speeds(speeds)?;
    if let Some(p) = &plot_path {
        report::check_writable(p)
            .with_context(|| format!("--plot {}: cannot write there", p.display()))?;
    }
    let rep = EigenReport::new(&b, &speeds)?;
    if json {
        bikecheck::outln!("{}", serde_json::to_string_pretty(&rep)?);
    } else {
        bikecheck::out!("{}", rep.to_table());
    }
    if let Some(p) = plot_path {
        plot::root_locus(&rep, &p, None)?;
        eprintln!("wrote root locus {}", p.display());
    }
    Ok(())
}

/// Where `bikecheck bicycle` writes its exports.
struct Exports {
    benchmark: Option<PathBuf>,
    mjcf: Option<PathBuf>,
    mjcf_speed: Option<f64>,
}

fn is_stdout(p: &std::path::Path) -> bool {
    p.as_os_str() == "-"
}

fn cmd_bicycle(spec: &str, json: bool, exports: Exports) -> Result<()> {
    use bikecheck::bicycle::{mjcf, params_file, PARAMETER_KEYS};
    let b = bikecheck::scene::resolve_bicycle_spec(spec)?;
    let warnings = b.check()?;
    // A parameter file's keys that the benchmark model does not use.
    let ignored = if presets::by_name(spec).is_none()
        && !spec.starts_with("scene:")
        && std::path::Path::new(spec).exists()
    {
        params_file::load(std::path::Path::new(spec))?.ignored
    } else {
        Vec::new()
    };
    let outputs = [&exports.benchmark, &exports.mjcf];
    let to_stdout = outputs
        .into_iter()
        .flatten()
        .filter(|p| is_stdout(p))
        .count();
    if to_stdout > 1 {
        anyhow::bail!("--export-benchmark - and --export-mjcf -: only one export can go to stdout");
    }
    for p in outputs.into_iter().flatten().filter(|p| !is_stdout(p)) {
        report::check_writable(p)
            .with_context(|| format!("{}: cannot write there", p.display()))?;
    }
    let mut written = Vec::new();
    if let Some(p) = &exports.benchmark {
        written.push((
            p.clone(),
            params_file::to_text(&b),
            "BicycleParameters file",
        ));
    }
    if let Some(p) = &exports.mjcf {
        let options = mjcf::MjcfOptions {
            speed: exports.mjcf_speed,
            ..Default::default()
        };
        let xml = mjcf::to_mjcf(&b, &options)
            .with_context(|| format!("--export-mjcf {}", p.display()))?;
        written.push((p.clone(), xml, "MuJoCo MJCF model"));
    }
    for (p, text, what) in &written {
        if is_stdout(p) {
            bikecheck::out!("{text}");
        } else {
            report::write_atomic(p, text.as_bytes())
                .with_context(|| format!("{}: cannot write", p.display()))?;
            eprintln!("wrote {what} {}", p.display());
        }
    }
    if to_stdout > 0 {
        return Ok(());
    }
    let reductions = run::reductions_text(&b, Default::default())?;
    if json {
        let mp = b.mass_properties();
        let huang = |r| bikecheck::analytic::huang::HuangParameters::from_bicycle(&b, r).ok();
        let parameters: serde_json::Map<String, serde_json::Value> = PARAMETER_KEYS
            .iter()
            .map(|k| {
                (
                    k.to_string(),
                    serde_json::json!(b.get(k).expect("every key")),
                )
            })
            .collect();
        let v = serde_json::json!({
            "bicycle": b.name,
            "parameters": parameters,
            "warnings": warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
            "ignored": ignored
                .iter()
                .map(|k| serde_json::json!({"key": k.key, "line": k.line, "reason": k.reason}))
                .collect::<Vec<_>>(),
            "mass_properties": mp,
            "huang": {
                "contact_line": huang(bikecheck::analytic::huang::InertiaReading::ContactLine),
                "as_published": huang(bikecheck::analytic::huang::InertiaReading::AsPublished),
            },
            "astrom": bikecheck::analytic::astrom::AstromParameters::from_bicycle(&b).ok(),
            "whipple": bikecheck::analytic::whipple::WhippleModel::from_bicycle(&b).ok(),
            "whipple_nonlinear": bikecheck::analytic::whipple_nonlinear::NonlinearWhipple::from_bicycle(&b)
                .ok()
                .map(|m| serde_json::json!({ "lengths": m.lengths, "masses": m.masses })),
        });
        bikecheck::outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        bikecheck::out!("{b}");
        if let Some(d) = presets::describe(&b.name) {
            bikecheck::outln!("  ({d})");
        }
        // Warnings went to stderr once, when the bicycle was resolved.
        for k in &ignored {
            bikecheck::outln!("  ignored: {} (line {}): {}", k.key, k.line, k.reason);
        }
        bikecheck::out!("{reductions}");
    }
    Ok(())
}

fn cmd_scenes() -> Result<()> {
    for (name, _) in scene::EMBEDDED {
        let s = LoadedScene::embedded(name).expect("embedded")?;
        bikecheck::outln!("{name:<24} {}", s.scene.description);
    }
    Ok(())
}

fn cmd_run(args: RunArgs) -> Result<i32> {
    let spec = args
        .scene
        .clone()
        .unwrap_or_else(|| scene::EMBEDDED[0].0.to_string());
    let mut loaded = LoadedScene::load(&spec)?;
    if let Some(d) = args.drive {
        loaded.scene.models.drive = d;
    }
    if let Some(r) = args.reference {
        if r == bikecheck::scene::Reference::WhippleNonlinear
            && !loaded
                .scene
                .models
                .run
                .iter()
                .any(|m| m == "whipple_nonlinear")
        {
            anyhow::bail!(
                "--reference whipple_nonlinear: {} does not run whipple_nonlinear (add it to [models] run)",
                loaded.origin
            );
        }
        loaded.scene.models.reference = r;
    }
    if let Some(h) = args.replay_horizon {
        let dt = args.dt.unwrap_or(loaded.scene.dt);
        scene::check_replay_horizon(h, dt)
            .map_err(|allowed| anyhow::anyhow!("--replay-horizon {h}: expected {allowed}"))?;
        loaded.scene.models.replay_horizon = Some(h);
    }
    let sink = if args.no_rrd {
        None
    } else if args.spawn {
        Some(Sink::Spawn)
    } else if let Some(addr) = &args.connect {
        Some(Sink::Connect(addr.clone()))
    } else {
        Some(Sink::File(args.rrd.clone().unwrap_or_else(|| {
            PathBuf::from(format!("bikecheck-{}.rrd", loaded.scene.name))
        })))
    };
    // Fail before the run on any unwritable output.
    if let Some(sink) = &sink {
        record::check_sink(sink)?;
    }
    for p in [&args.csv, &args.json].into_iter().flatten() {
        report::check_writable(p)
            .with_context(|| format!("{}: cannot write there", p.display()))?;
    }
    let opts = RunOptions {
        duration: args.duration,
        dt: args.dt,
        analytic_only: args.analytic_only,
        progress: true,
    };
    let out = run::run(&loaded, &opts)?;
    bikecheck::out!("{}", report::summary_table(&out));
    let mut wrote = Vec::new();
    if let Some(p) = &args.json {
        report::write_atomic(
            p,
            serde_json::to_string_pretty(&report::to_json(&out))?.as_bytes(),
        )?;
        wrote.push(format!("summary JSON    {}", p.display()));
    }
    if let Some(p) = &args.csv {
        report::write_atomic(p, &report::to_csv(&out)?)?;
        wrote.push(format!("time series CSV {}", p.display()));
    }
    if let Some(sink) = sink {
        let trace = report::to_trace(&out);
        let summary = record::record(&trace, &RecordSettings::new(sink.clone()))?;
        match sink {
            Sink::File(p) => wrote.push(format!(
                "Rerun recording {} ({} bytes): open it with `rerun {}` (viewer: `pip install rerun-sdk==0.36.*` or `cargo install rerun-cli --version 0.36.*`)",
                p.display(),
                summary.file_bytes.unwrap_or(0),
                p.display()
            )),
            Sink::Spawn => wrote.push("recording sent to a spawned Rerun viewer".into()),
            Sink::Connect(a) => wrote.push(format!("recording streamed to {}", record::connect_url(&a))),
        }
    }
    for w in wrote {
        bikecheck::outln!("wrote {w}");
    }
    if let Some(e) = out.engine.as_ref().and_then(|e| e.error.clone()) {
        eprintln!("error: {e}");
        return Ok(1);
    }
    Ok(0)
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        None => cmd_run(RunArgs::default()),
        Some(Command::Run(a)) => cmd_run(a),
        Some(Command::Eigen {
            bicycle,
            speeds,
            json,
            plot,
        }) => cmd_eigen(&bicycle, &speeds, json, plot).map(|_| 0),
        Some(Command::Bicycle {
            bicycle,
            json,
            export_benchmark,
            export_mjcf,
            mjcf_speed,
        }) => cmd_bicycle(
            &bicycle,
            json,
            Exports {
                benchmark: export_benchmark,
                mjcf: export_mjcf,
                mjcf_speed,
            },
        )
        .map(|_| 0),
        Some(Command::Scenes) => cmd_scenes().map(|_| 0),
        Some(Command::Stability(a)) => bikecheck::stability::run_command(a).map(|_| 0),
        Some(Command::Sweep(a)) => bikecheck::sweep::cmd_sweep(a),
        Some(Command::Merge(a)) => bikecheck::sweep::cmd_merge(a),
    };
    // Every stream and file is closed by now (dropped inside the commands): exiting is safe.
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(2);
        }
    }
}
