//! Scene files: one TOML file describes a run (bicycle, initial state, steer, drive, duration,
//! step, models, tolerances, outputs). Unknown keys are rejected; every error names the file,
//! the line and the key, and says what is allowed.
//!
//! All quantities SI (angles in radians), public sign convention (roll right, steer right
//! positive). See `scenes/*.toml` for annotated examples; [`EMBEDDED`] lists the scenes
//! compiled into the binary.

use crate::analytic::huang::{Eq18Reading, Eq19Inertia, InertiaReading};
use crate::bicycle::{params_file, presets, Bicycle};
use crate::input::{self, fmt_num};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Scenes compiled into the binary: (name, TOML text). The first is the default.
pub const EMBEDDED: &[(&str, &str)] = &[
    (
        "huang_balance",
        include_str!("../scenes/huang_balance.toml"),
    ),
    (
        "huang_sine_steer",
        include_str!("../scenes/huang_sine_steer.toml"),
    ),
    (
        "benchmark_stable_5ms",
        include_str!("../scenes/benchmark_stable_5ms.toml"),
    ),
    (
        "benchmark_weave_3ms",
        include_str!("../scenes/benchmark_weave_3ms.toml"),
    ),
    (
        "benchmark_capsize_7ms",
        include_str!("../scenes/benchmark_capsize_7ms.toml"),
    ),
    ("countersteer", include_str!("../scenes/countersteer.toml")),
    ("tms", include_str!("../scenes/tms.toml")),
    ("large_lean", include_str!("../scenes/large_lean.toml")),
];

/// A parsed, validated scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name (file stem of outputs).
    pub name: String,
    /// One-line description.
    #[serde(default)]
    pub description: String,
    /// Simulated duration, s.
    pub duration: f64,
    /// Time step of the engine and the models, s.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Which bicycle.
    pub bicycle: BicycleSpec,
    /// Initial state.
    pub initial: InitialSpec,
    /// How the steer is driven.
    #[serde(default)]
    pub steer: SteerSpec,
    /// How the rear wheel is driven.
    #[serde(default)]
    pub drive: DriveSpec,
    /// Engine settings.
    #[serde(default)]
    pub engine: EngineSpec,
    /// Which analytic models to run and how.
    #[serde(default)]
    pub models: ModelsSpec,
    /// Tolerances for the divergence time, per state.
    #[serde(default)]
    pub tolerances: Tolerances,
    /// Output settings.
    #[serde(default)]
    pub outputs: OutputsSpec,
}

fn default_dt() -> f64 {
    1e-3
}

/// Which bicycle: a preset or a BicycleParameters file, plus per-parameter overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct BicycleSpec {
    /// Preset name: `benchmark`, `huang`, `tms`.
    pub preset: Option<String>,
    /// Path to a BicycleParameters `*Benchmark.txt` file (relative to the scene file).
    pub file: Option<PathBuf>,
    /// Parameter overrides by Meijaard key (`w`, `c`, `lam`, `mB`, ...), SI units.
    #[serde(default)]
    pub overrides: BTreeMap<String, f64>,
}

/// Initial state, public convention.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Forward speed, m/s.
    pub speed: f64,
    /// Roll, rad (positive = lean right).
    #[serde(default)]
    pub roll: f64,
    /// Roll rate, rad/s.
    #[serde(default)]
    pub roll_rate: f64,
    /// Steer, rad (positive = steer right).
    #[serde(default)]
    pub steer: f64,
    /// Steer rate, rad/s.
    #[serde(default)]
    pub steer_rate: f64,
}

/// How the steer is driven.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum SteerSpec {
    /// No steer torque: the steer is free (the Whipple case).
    #[default]
    Free,
    /// The steer angle follows a signal.
    Prescribed {
        /// The signal.
        signal: Signal,
    },
    /// A rider who only steers: a PD law into the lean, steer_cmd = kp roll + kd roll_rate,
    /// through a second-order rider filter.
    Controller(ControllerSpec),
    /// A steer torque profile, N m.
    Torque {
        /// The torque signal (its value is a torque in N m).
        signal: Signal,
    },
}

/// A scalar signal of time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Signal {
    /// `value` for all t.
    Constant {
        /// Value.
        value: f64,
    },
    /// 0 before `time`, `value` after; optionally back to 0 after `time + width`.
    Step {
        /// Value after the step.
        value: f64,
        /// Step time, s.
        time: f64,
        /// Duration of the pulse, s (a step when absent).
        width: Option<f64>,
    },
    /// `offset + amplitude sin(2 pi frequency t + phase)`.
    Sine {
        /// Amplitude.
        amplitude: f64,
        /// Frequency, Hz.
        frequency: f64,
        /// Phase, rad.
        #[serde(default)]
        phase: f64,
        /// Offset.
        #[serde(default)]
        offset: f64,
    },
    /// Linear chirp from `f0` to `f1` Hz over `duration` s: `amplitude sin(2 pi (f0 t + (f1 -
    /// f0) t^2 / (2 duration)))`.
    Chirp {
        /// Amplitude.
        amplitude: f64,
        /// Start frequency, Hz.
        f0: f64,
        /// End frequency, Hz.
        f1: f64,
        /// Sweep duration, s.
        duration: f64,
    },
    /// Samples from a CSV file with columns `time,value` (header row), linearly
    /// interpolated, held at the ends. Path relative to the scene file.
    Csv {
        /// File path.
        path: PathBuf,
    },
}

/// The rider's PD steer law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Proportional gain on roll, rad of steer per rad of roll (positive = steer into the
    /// lean). Required unless `design` is given.
    pub kp: Option<f64>,
    /// Derivative gain on roll rate, s.
    pub kd: Option<f64>,
    /// Design kp, kd by pole placement on an analytic model instead.
    pub design: Option<DesignSpec>,
    /// Natural frequency of the rider's second-order steer filter, rad/s.
    #[serde(default = "default_filter_frequency")]
    pub filter_frequency: f64,
    /// Damping ratio of the rider's steer filter.
    #[serde(default = "default_filter_damping")]
    pub filter_damping: f64,
    /// Roll setpoint the rider aims for (rad), to command turns.
    #[serde(default)]
    pub roll_setpoint: Option<Signal>,
}

fn default_filter_frequency() -> f64 {
    40.0
}
fn default_filter_damping() -> f64 {
    0.8
}

/// Pole placement of the PD gains on a second-order model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSpec {
    /// Model to design on: `huang` or `astrom`.
    pub model: String,
    /// Desired closed-loop natural frequency, rad/s.
    pub natural_frequency: f64,
    /// Desired closed-loop damping ratio.
    pub damping: f64,
}

/// How the rear wheel is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum DriveSpec {
    /// No torque (the Whipple case).
    #[default]
    Free,
    /// Rear wheel held at its initial spin by a velocity motor (Huang's omega_1 constant).
    ConstantRearWheelSpeed,
}

/// Engine settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineSpec {
    /// rapier world steps per scene step `dt` (default 16; see
    /// [`crate::engine::EngineSettings::rapier_steps`]).
    #[serde(default = "default_rapier_steps")]
    pub rapier_steps: usize,
    /// Solver substeps per rapier step (default 1).
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// Iterations of rapier's stabilization pass per substep (default 2; see
    /// [`crate::engine::EngineSettings::stabilization_iterations`]).
    #[serde(default = "default_stabilization_iterations")]
    pub stabilization_iterations: usize,
    /// Coulomb friction coefficient between tyres and ground.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Tyre crown radius, m (0 = knife edge).
    #[serde(default)]
    pub tyre_crown_radius: f64,
    /// Tyre-ground contact compliance: `step_tied` (the default: stiffness tied to the rapier
    /// step, rigid as it shrinks) or `rapier` (rapier's default soft contact, 60 Hz; see
    /// [`crate::engine::ContactSoftness`]).
    #[serde(default)]
    pub contact: ContactSpec,
}

/// The engine's contact compliance as a user chooses it: `engine.contact` in a scene file
/// (`rapier`, `step_tied`) and `--contact` on the command line (`rapier`, `step-tied`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "kebab-case")]
pub enum ContactSpec {
    /// rapier's default soft contact.
    Rapier,
    /// A stiffness tied to the step, rigid as dt -> 0 (`ContactSoftness::STEP_TIED`).
    #[default]
    StepTied,
}

impl ContactSpec {
    /// The engine setting.
    pub fn softness(self) -> crate::engine::ContactSoftness {
        match self {
            ContactSpec::Rapier => crate::engine::ContactSoftness::RapierDefault,
            ContactSpec::StepTied => crate::engine::ContactSoftness::STEP_TIED,
        }
    }
}

fn default_stabilization_iterations() -> usize {
    crate::engine::EngineSettings::default().stabilization_iterations
}

fn default_substeps() -> usize {
    crate::engine::EngineSettings::default().substeps
}
fn default_rapier_steps() -> usize {
    crate::engine::EngineSettings::default().rapier_steps
}
fn default_friction() -> f64 {
    1.0
}

impl Default for EngineSpec {
    fn default() -> Self {
        EngineSpec {
            rapier_steps: default_rapier_steps(),
            substeps: default_substeps(),
            stabilization_iterations: default_stabilization_iterations(),
            friction: 1.0,
            tyre_crown_radius: 0.0,
            contact: ContactSpec::default(),
        }
    }
}

/// How an analytic model is driven in the comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum DriveMode {
    /// The model is fed the engine's measured steer (motor error does not count).
    #[default]
    Replay,
    /// The model runs the scene's own steer law on its own state.
    ClosedLoop,
}

impl DriveMode {
    /// Name in scene files and reports.
    pub fn name(self) -> &'static str {
        match self {
            DriveMode::Replay => "replay",
            DriveMode::ClosedLoop => "closed_loop",
        }
    }
}

/// What the models' errors are measured against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
#[value(rename_all = "snake_case")]
pub enum Reference {
    /// The engine (the cross-check: model error plus the engine's own error).
    #[default]
    Engine,
    /// The exact nonlinear Whipple model (the small-angle approximation's error alone).
    WhippleNonlinear,
}

impl Reference {
    /// Name in scene files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Reference::Engine => "engine",
            Reference::WhippleNonlinear => "whipple_nonlinear",
        }
    }
}

/// Which models to run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelsSpec {
    /// Models: any of `huang`, `huang_as_published`, `astrom`, `whipple`, `whipple_nonlinear`.
    #[serde(default = "default_models")]
    pub run: Vec<String>,
    /// `replay` or `closed_loop`.
    #[serde(default)]
    pub drive: DriveMode,
    /// Huang's I_xx reading for the model called `huang`.
    #[serde(default)]
    pub huang_inertia: InertiaReading,
    /// Huang's eq 18 coefficient reading.
    #[serde(default)]
    pub huang_eq18: Eq18Reading,
    /// Huang's eq 19 inertia reading (`as_printed` I_yy or `yaw` I_zz).
    #[serde(default)]
    pub huang_eq19: Eq19Inertia,
    /// With `drive = "replay"`: restart each model from the engine's roll, roll rate, heading
    /// and position every this many seconds, so the errors measure a prediction over that
    /// horizon (default: none, one prediction over the whole run). An open-loop unstable
    /// bicycle amplifies any mismatch by e^(s t) in replay; this bounds t.
    #[serde(default)]
    pub replay_horizon: Option<f64>,
    /// What the model errors are measured against: `engine` (default) or
    /// `whipple_nonlinear` (which must then be in `run`).
    #[serde(default)]
    pub reference: Reference,
}

fn default_models() -> Vec<String> {
    ["huang", "astrom", "whipple", "whipple_nonlinear"]
        .map(String::from)
        .to_vec()
}

impl Default for ModelsSpec {
    fn default() -> Self {
        ModelsSpec {
            run: default_models(),
            drive: DriveMode::default(),
            huang_inertia: InertiaReading::default(),
            huang_eq18: Eq18Reading::default(),
            huang_eq19: Eq19Inertia::default(),
            replay_horizon: None,
            reference: Reference::default(),
        }
    }
}

/// Model names accepted in `models.run`.
pub const MODEL_NAMES: [&str; 5] = [
    "huang",
    "huang_as_published",
    "astrom",
    "whipple",
    "whipple_nonlinear",
];

/// Absolute error thresholds for the divergence time of each state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tolerances {
    /// Roll, rad.
    #[serde(default = "tol_roll")]
    pub roll: f64,
    /// Roll rate, rad/s.
    #[serde(default = "tol_roll_rate")]
    pub roll_rate: f64,
    /// Steer, rad.
    #[serde(default = "tol_roll")]
    pub steer: f64,
    /// Yaw, rad.
    #[serde(default = "tol_yaw")]
    pub yaw: f64,
}

fn tol_roll() -> f64 {
    0.01
}
fn tol_roll_rate() -> f64 {
    0.05
}
fn tol_yaw() -> f64 {
    0.05
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            roll: tol_roll(),
            roll_rate: tol_roll_rate(),
            steer: tol_roll(),
            yaw: tol_yaw(),
        }
    }
}

/// Output settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[derive(Default)]
pub struct OutputsSpec {
    /// Interval between logged samples in the recording and the CSV, s (default: 0.01 s,
    /// or dt when dt is longer, see [`OutputsSpec::interval`]).
    #[serde(default)]
    pub log_every: Option<f64>,
}

/// Default interval between logged samples, s.
pub const DEFAULT_LOG_EVERY: f64 = 0.01;

impl OutputsSpec {
    /// The interval between logged samples for a step `dt`, s: the one given, or
    /// [`DEFAULT_LOG_EVERY`] but never shorter than a step.
    pub fn interval(&self, dt: f64) -> f64 {
        self.log_every.unwrap_or(DEFAULT_LOG_EVERY.max(dt))
    }
}

/// A scene that cannot be used, located in its file.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file cannot be read: missing, not a regular file, larger than
    /// [`input::MAX_INPUT_BYTES`], or not UTF-8 (the message says which).
    #[error(transparent)]
    Io(input::InputError),
    /// TOML syntax, unknown key or wrong type (the message has line, column and key).
    #[error("{path}: {message}")]
    Parse {
        /// File path.
        path: String,
        /// toml's message, with line, column and a snippet.
        message: String,
    },
    /// A value that parses but is not allowed.
    #[error("{path}:{line}: key '{key}' = {value}: {allowed}")]
    Invalid {
        /// File path.
        path: String,
        /// 1-based line (0 when the key is absent from the file and a default is wrong).
        line: usize,
        /// Dotted key, e.g. `initial.speed`.
        key: String,
        /// The value, as text.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// Something no real bicycle has, refused because `--strict` asked.
    #[error("{0} (--strict refuses what no real bicycle has)")]
    Implausible(SceneWarning),
}

/// A scene with where it came from (for relative paths and messages).
#[derive(Debug, Clone)]
pub struct LoadedScene {
    /// The scene.
    pub scene: Scene,
    /// The file's text.
    pub text: String,
    /// Where it came from (`<embedded:name>` for built-in scenes).
    pub origin: String,
    /// Folder for relative paths.
    pub base_dir: PathBuf,
}

impl LoadedScene {
    /// The embedded scene `name`.
    pub fn embedded(name: &str) -> Option<Result<Self, SceneError>> {
        EMBEDDED
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, text)| parse(text, &format!("<embedded:{n}.toml>"), Path::new(".")))
    }

    /// Load a scene from a path, or an embedded scene by name when no such file exists.
    /// What no real bicycle has is a warning ([`LoadedScene::check_plausible`]).
    pub fn load(spec: &str) -> Result<Self, SceneError> {
        Self::load_with(spec, Plausibility::Warn)
    }

    /// [`LoadedScene::load`], with what no real bicycle has handled as `policy` says.
    pub fn load_with(spec: &str, policy: Plausibility) -> Result<Self, SceneError> {
        let path = Path::new(spec);
        if !path.exists() {
            let name = spec.trim_end_matches(".toml");
            if let Some((n, text)) = EMBEDDED.iter().find(|(n, _)| *n == name) {
                return parse_with(
                    text,
                    &format!("<embedded:{n}.toml>"),
                    Path::new("."),
                    policy,
                );
            }
        }
        // At most input::MAX_INPUT_BYTES, from a regular file: `/dev/zero` is refused.
        let text = input::read_to_string(path).map_err(SceneError::Io)?;
        let base = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        parse_with(&text, spec, &base, policy)
    }

    /// The bicycle the scene describes (preset or file, overrides applied, validated).
    pub fn bicycle(&self) -> Result<Bicycle, SceneError> {
        resolve_bicycle(&self.scene, &self.text, &self.origin, &self.base_dir)
    }

    /// Resolve a path given in the scene relative to the scene's folder.
    pub fn resolve_path(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

    /// An invalid-value error for `key`, located in this scene's text.
    pub fn invalid(&self, key: &str, value: impl Shown, allowed: impl ToString) -> SceneError {
        invalid(&self.text, &self.origin, key, value, allowed)
    }

    /// Where the bicycle parameter `key` (`c`, `mB`, ...) comes from in this scene: its
    /// override (`bicycle.overrides.c`), else the preset or file line (`bicycle.preset (c)`),
    /// as (line, key for messages); line 0 when none is written.
    pub fn bicycle_key(&self, key: &str) -> (usize, String) {
        let text = &self.text;
        let over = format!("bicycle.overrides.{key}");
        if self.scene.bicycle.overrides.contains_key(key) {
            if let Some(line) = locate_key(text, &over) {
                return (line, over);
            }
        }
        for source in ["bicycle.preset", "bicycle.file"] {
            if let Some(line) = locate_key(text, source) {
                return (line, format!("{source} ({key})"));
            }
        }
        (0, format!("bicycle ({key})"))
    }

    /// What in this scene no real bicycle has (see [`crate::bicycle::plausible`]): each
    /// implausible parameter of the bicycle and the engine's friction, located in the file.
    /// The models run them as given. Errors: those of [`LoadedScene::bicycle`].
    pub fn implausible(&self) -> Result<Vec<SceneWarning>, SceneError> {
        let bicycle = self.bicycle()?;
        let mut out: Vec<SceneWarning> = bicycle
            .implausible()
            .into_iter()
            .map(|i| {
                let (line, key) = self.bicycle_key(i.key);
                SceneWarning {
                    path: self.origin.clone(),
                    line,
                    key,
                    text: i.to_string(),
                }
            })
            .collect();
        let mu = self.scene.engine.friction;
        if let Err(expected) = crate::bicycle::plausible::check_friction(mu) {
            out.push(SceneWarning {
                path: self.origin.clone(),
                line: locate_key(&self.text, "engine.friction").unwrap_or(0),
                key: "engine.friction".into(),
                text: format!(
                    "{} (tyre-ground friction) is outside what real tyres have: expected {expected}",
                    fmt_num(mu)
                ),
            });
        }
        Ok(out)
    }

    /// Handle what no real bicycle has ([`LoadedScene::implausible`]) as `policy` says: warn
    /// about each, once per process on stderr; refuse the first (the error says why); or
    /// nothing.
    pub fn check_plausible(&self, policy: Plausibility) -> Result<(), SceneError> {
        if policy == Plausibility::Quiet {
            return Ok(());
        }
        let found = self.implausible()?;
        if policy == Plausibility::Refuse {
            if let Some(w) = found.into_iter().next() {
                return Err(SceneError::Implausible(w));
            }
            return Ok(());
        }
        for w in &found {
            crate::bicycle::print_once(
                "warning",
                &format!("{w}; the models run it as given (--strict refuses it)"),
            );
        }
        Ok(())
    }

    /// Refuse, located in this scene, a bicycle the engine cannot simulate (a zero mass, a
    /// zero radius, an inertia no rigid body has), before any model runs.
    pub fn check_engine(&self, bicycle: &Bicycle) -> Result<(), SceneError> {
        let (field, value, why) = match crate::engine::check_bicycle(bicycle) {
            Ok(()) => return Ok(()),
            Err(crate::engine::EngineError::Unsupported { field, value, why }) => {
                (field, value, why)
            }
            Err(crate::engine::EngineError::Parameters(
                crate::bicycle::ParameterError::Invalid {
                    field,
                    value,
                    allowed,
                    ..
                },
            )) => (field, value, allowed),
            Err(other) => (String::from("bicycle"), f64::NAN, other.to_string()),
        };
        let param = field
            .split_whitespace()
            .next()
            .unwrap_or(&field)
            .to_string();
        let (line, key) = self.bicycle_key(&param);
        Err(SceneError::Invalid {
            path: self.origin.clone(),
            line,
            key: if field == param {
                key
            } else {
                format!("{key}: {field}")
            },
            value: fmt_num(value),
            allowed: format!(
                "the engine cannot simulate it: {why} (--analytic-only runs the analytic models alone)"
            ),
        })
    }
}

/// What to do with what no real bicycle has ([`LoadedScene::implausible`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Plausibility {
    /// A warning on stderr, once per process (the default).
    #[default]
    Warn,
    /// An error ([`SceneError::Implausible`]): `--strict`.
    Refuse,
    /// Neither: the caller reports it (a sweep, once for all its cases).
    Quiet,
}

/// Something in a scene that no real bicycle has, located in its file (a warning, or an
/// error with `--strict`).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneWarning {
    /// File path.
    pub path: String,
    /// 1-based line (0 when the value is not written in the file: a preset's own).
    pub line: usize,
    /// Dotted key (`bicycle.overrides.c`, `bicycle.preset (c)`, `engine.friction`).
    pub key: String,
    /// The value and the range expected.
    pub text: String,
}

impl std::fmt::Display for SceneWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}:{}: key '{}': {}",
            self.path, self.line, self.key, self.text
        )
    }
}

/// A value as a scene message shows it: a number short ([`fmt_num`]: `1e300`, not 300
/// digits), text as written.
pub trait Shown {
    /// The value's text in a message.
    fn shown(&self) -> String;
}

impl Shown for f64 {
    fn shown(&self) -> String {
        fmt_num(*self)
    }
}

impl Shown for usize {
    fn shown(&self) -> String {
        self.to_string()
    }
}

impl Shown for str {
    fn shown(&self) -> String {
        self.to_string()
    }
}

impl Shown for String {
    fn shown(&self) -> String {
        self.clone()
    }
}

impl<T: Shown + ?Sized> Shown for &T {
    fn shown(&self) -> String {
        (**self).shown()
    }
}

/// The most steps a run may take (every engine state is kept: a few hundred bytes a step).
pub const MAX_STEPS: f64 = 2.0e7;

/// Which of a run's step and duration a timing rule blames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    /// The step, dt.
    Dt,
    /// The duration.
    Duration,
}

/// The rules for a run's step `dt` and `duration` (s), the same for scene files and the
/// command line: 0 < dt <= 0.02 s, a duration from two steps to 3600 s, at most
/// [`MAX_STEPS`] steps. On failure: which one to blame, and what is allowed. `changed` names
/// the one the user changed, blamed when each is fine alone but not with the other; with
/// `None` (both from one file) a step too short for the duration is the step's fault, a
/// duration under two steps the duration's.
pub fn check_timing(
    dt: f64,
    duration: f64,
    changed: Option<Timing>,
) -> Result<(), (Timing, String)> {
    if !(dt.is_finite() && dt > 0.0 && dt <= 0.02) {
        return Err((Timing::Dt, "a step 0 < dt <= 0.02 s".into()));
    }
    let from_two_steps = || {
        format!(
            "a duration from two steps (2 dt = {} s) to 3600 s",
            fmt_num(2.0 * dt)
        )
    };
    if !(duration.is_finite() && duration > 0.0 && duration <= 3600.0) {
        return Err((Timing::Duration, from_two_steps()));
    }
    if duration / dt > MAX_STEPS {
        return Err(match changed.unwrap_or(Timing::Dt) {
            Timing::Dt => (
                Timing::Dt,
                format!(
                    "at most {MAX_STEPS:e} steps over the duration of {} s: a step dt >= {} s",
                    fmt_num(duration),
                    fmt_num(duration / MAX_STEPS)
                ),
            ),
            Timing::Duration => (
                Timing::Duration,
                format!(
                    "at most {MAX_STEPS:e} steps of dt = {} s: a duration up to {} s",
                    fmt_num(dt),
                    fmt_num(dt * MAX_STEPS)
                ),
            ),
        });
    }
    if duration < 2.0 * dt {
        return Err(match changed.unwrap_or(Timing::Duration) {
            Timing::Dt => (
                Timing::Dt,
                format!(
                    "at least two steps in the duration of {} s: a step dt <= {} s",
                    fmt_num(duration),
                    fmt_num(duration / 2.0)
                ),
            ),
            Timing::Duration => (Timing::Duration, from_two_steps()),
        });
    }
    Ok(())
}

/// Parse and validate scene text. `origin` names the file in messages. What no real bicycle
/// has is a warning ([`LoadedScene::check_plausible`]).
pub fn parse(text: &str, origin: &str, base_dir: &Path) -> Result<LoadedScene, SceneError> {
    parse_with(text, origin, base_dir, Plausibility::Warn)
}

/// [`parse`], with what no real bicycle has handled as `policy` says.
pub fn parse_with(
    text: &str,
    origin: &str,
    base_dir: &Path,
    policy: Plausibility,
) -> Result<LoadedScene, SceneError> {
    let scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse {
        path: origin.to_string(),
        message: e.to_string(),
    })?;
    let loaded = LoadedScene {
        scene,
        text: text.to_string(),
        origin: origin.to_string(),
        base_dir: base_dir.to_path_buf(),
    };
    validate(&loaded)?;
    loaded.check_plausible(policy)?;
    Ok(loaded)
}

fn invalid(
    text: &str,
    origin: &str,
    key: &str,
    value: impl Shown,
    allowed: impl ToString,
) -> SceneError {
    SceneError::Invalid {
        path: origin.to_string(),
        line: locate_key(text, key).unwrap_or(0),
        key: key.to_string(),
        value: value.shown(),
        allowed: allowed.to_string(),
    }
}

/// Line (1-based) where a dotted key such as `initial.speed` or `steer.signal.amplitude` is
/// set: the key's last segment inside the table named by the rest, or written as a dotted key
/// or an inline table field. A best-effort textual search (the TOML has parsed already).
pub fn locate_key(text: &str, dotted: &str) -> Option<usize> {
    let parts: Vec<&str> = dotted.split('.').collect();
    let (last, tables) = parts.split_last()?;
    let mut current: Vec<String> = Vec::new();
    let mut fallback = None;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.starts_with('[') {
            let name = line.trim_matches(|c| c == '[' || c == ']').trim();
            current = name.split('.').map(|s| s.trim().to_string()).collect();
            continue;
        }
        let Some((lhs, rhs)) = line.split_once('=') else {
            continue;
        };
        let lhs: Vec<String> = lhs
            .trim()
            .split('.')
            .map(|s| s.trim().to_string())
            .collect();
        let mut full = current.clone();
        full.extend(lhs.iter().cloned());
        let want: Vec<String> = parts.iter().map(|s| s.to_string()).collect();
        if full == want {
            return Some(i + 1);
        }
        // Inline table: `signal = { kind = "sine", amplitude = 0.05 }`.
        if full.len() < want.len() && want.starts_with(&full) && rhs.contains(&last.to_string()) {
            fallback = fallback.or(Some(i + 1));
        }
        if full.last().map(String::as_str) == Some(*last) && tables.is_empty() {
            fallback = fallback.or(Some(i + 1));
        }
    }
    fallback.or_else(|| {
        // The table header itself: the key names a table (`steer`), or is defaulted inside
        // one (`steer.filter_frequency` -> `[steer]`).
        let header_of = |name: String| text.lines().position(|l| l.trim() == name).map(|i| i + 1);
        header_of(format!("[{dotted}]")).or_else(|| header_of(format!("[{}]", tables.join("."))))
    })
}

fn resolve_bicycle(
    scene: &Scene,
    text: &str,
    origin: &str,
    base: &Path,
) -> Result<Bicycle, SceneError> {
    let spec = &scene.bicycle;
    let mut bicycle = match (&spec.preset, &spec.file) {
        (Some(name), None) => presets::by_name(name).ok_or_else(|| {
            invalid(
                text,
                origin,
                "bicycle.preset",
                format!("\"{name}\""),
                format!("one of {}", presets::PRESET_NAMES.join(", ")),
            )
        })?,
        (None, Some(file)) => {
            let path = if file.is_absolute() {
                file.clone()
            } else {
                base.join(file)
            };
            let f = params_file::load(&path).map_err(|e| {
                invalid(
                    text,
                    origin,
                    "bicycle.file",
                    format!("\"{}\"", file.display()),
                    e.to_string(),
                )
            })?;
            params_file::note_ignored_once(&f, &path.display().to_string());
            f.bicycle
        }
        _ => {
            return Err(invalid(
                text,
                origin,
                "bicycle",
                "(table)",
                "exactly one of 'preset' or 'file'",
            ))
        }
    };
    for (key, value) in &spec.overrides {
        bicycle.set(key, *value).map_err(|e| {
            invalid(
                text,
                origin,
                &format!("bicycle.overrides.{key}"),
                value,
                e.to_string(),
            )
        })?;
    }
    let warnings = bicycle.check().map_err(|e| match &e {
        crate::bicycle::ParameterError::Invalid { field, value, .. } => {
            let key = field.split_whitespace().next().unwrap_or(field);
            let line = locate_key(text, &format!("bicycle.overrides.{key}"))
                .or_else(|| locate_key(text, "bicycle.preset"))
                .or_else(|| locate_key(text, "bicycle.file"))
                .unwrap_or(0);
            SceneError::Invalid {
                path: origin.to_string(),
                line,
                key: format!("bicycle ({field})"),
                value: fmt_num(*value),
                allowed: e.to_string(),
            }
        }
        other => invalid(text, origin, "bicycle", "", other.to_string()),
    })?;
    crate::bicycle::warn_once(&warnings);
    Ok(bicycle)
}

fn check_signal(s: &LoadedScene, key: &str, sig: &Signal) -> Result<(), SceneError> {
    let finite = |k: &str, v: f64| -> Result<(), SceneError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(s.invalid(&format!("{key}.{k}"), v, "a finite number"))
        }
    };
    match sig {
        Signal::Constant { value } => finite("value", *value),
        Signal::Step { value, time, width } => {
            finite("value", *value)?;
            finite("time", *time)?;
            if let Some(w) = width {
                if !(w.is_finite() && *w > 0.0) {
                    return Err(s.invalid(&format!("{key}.width"), w, "a pulse width > 0 s"));
                }
            }
            Ok(())
        }
        Signal::Sine {
            amplitude,
            frequency,
            phase,
            offset,
        } => {
            finite("amplitude", *amplitude)?;
            finite("phase", *phase)?;
            finite("offset", *offset)?;
            if !(frequency.is_finite() && *frequency >= 0.0) {
                return Err(s.invalid(
                    &format!("{key}.frequency"),
                    frequency,
                    "a frequency >= 0 Hz",
                ));
            }
            Ok(())
        }
        Signal::Chirp {
            amplitude,
            f0,
            f1,
            duration,
        } => {
            finite("amplitude", *amplitude)?;
            for (k, v) in [("f0", f0), ("f1", f1)] {
                if !(v.is_finite() && *v >= 0.0) {
                    return Err(s.invalid(&format!("{key}.{k}"), v, "a frequency >= 0 Hz"));
                }
            }
            if !(duration.is_finite() && *duration > 0.0) {
                return Err(s.invalid(&format!("{key}.duration"), duration, "a duration > 0 s"));
            }
            Ok(())
        }
        Signal::Csv { path } => {
            let p = s.resolve_path(path);
            crate::signal::CsvSignal::load(&p).map(|_| ()).map_err(|e| {
                s.invalid(
                    &format!("{key}.path"),
                    format!("\"{}\"", path.display()),
                    e.to_string(),
                )
            })
        }
    }
}

/// The rule for a replay horizon `h` (s) at step `dt` (s); on failure, what is allowed.
/// One step would restart every sample from the engine itself: errors zero by construction.
pub fn check_replay_horizon(h: f64, dt: f64) -> Result<(), String> {
    if h.is_finite() && h >= 2.0 * dt {
        Ok(())
    } else {
        Err(format!(
            "a horizon in seconds of at least two steps (2 dt = {} s)",
            2.0 * dt
        ))
    }
}

fn validate(s: &LoadedScene) -> Result<(), SceneError> {
    let sc = &s.scene;
    let positive = |key: &str, v: f64, what: &str| -> Result<(), SceneError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(s.invalid(key, v, what))
        }
    };
    if sc.name.trim().is_empty()
        || !sc
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(s.invalid(
            "name",
            format!("\"{}\"", sc.name),
            "a non-empty name of letters, digits, '_' or '-' (it names output files)",
        ));
    }
    check_timing(sc.dt, sc.duration, None).map_err(|(which, allowed)| match which {
        Timing::Dt => s.invalid("dt", sc.dt, allowed),
        Timing::Duration => s.invalid("duration", sc.duration, allowed),
    })?;
    let init = &sc.initial;
    for (k, v) in [
        ("initial.speed", init.speed),
        ("initial.roll", init.roll),
        ("initial.roll_rate", init.roll_rate),
        ("initial.steer", init.steer),
        ("initial.steer_rate", init.steer_rate),
    ] {
        if !v.is_finite() {
            return Err(s.invalid(k, v, "a finite number"));
        }
    }
    if init.speed < 0.0 || init.speed > 50.0 {
        return Err(s.invalid(
            "initial.speed",
            init.speed,
            "a forward speed from 0 to 50 m/s",
        ));
    }
    if init.roll.abs() >= 1.2 {
        return Err(s.invalid("initial.roll", init.roll, "|roll| < 1.2 rad (about 69 deg)"));
    }
    if init.steer.abs() >= 1.2 {
        return Err(s.invalid("initial.steer", init.steer, "|steer| < 1.2 rad"));
    }
    match &sc.steer {
        SteerSpec::Free => {}
        SteerSpec::Prescribed { signal } => check_signal(s, "steer.signal", signal)?,
        SteerSpec::Torque { signal } => check_signal(s, "steer.signal", signal)?,
        SteerSpec::Controller(c) => {
            match (&c.kp, &c.kd, &c.design) {
                (Some(kp), Some(kd), None) => {
                    for (k, v) in [("steer.kp", kp), ("steer.kd", kd)] {
                        if !v.is_finite() {
                            return Err(s.invalid(k, v, "a finite gain"));
                        }
                    }
                }
                (None, None, Some(d)) => {
                    if d.model != "huang" && d.model != "astrom" {
                        return Err(s.invalid(
                            "steer.design.model",
                            format!("\"{}\"", d.model),
                            "\"huang\" or \"astrom\"",
                        ));
                    }
                    positive(
                        "steer.design.natural_frequency",
                        d.natural_frequency,
                        "a frequency > 0 rad/s",
                    )?;
                    positive("steer.design.damping", d.damping, "a damping ratio > 0")?;
                }
                _ => {
                    return Err(s.invalid(
                        "steer",
                        "controller",
                        "either both 'kp' and 'kd', or a 'design' table, not both",
                    ))
                }
            }
            positive(
                "steer.filter_frequency",
                c.filter_frequency,
                "a frequency > 0 rad/s",
            )?;
            positive(
                "steer.filter_damping",
                c.filter_damping,
                "a damping ratio > 0",
            )?;
            if let Some(sp) = &c.roll_setpoint {
                check_signal(s, "steer.roll_setpoint", sp)?;
            }
            if init.speed <= 0.0 {
                return Err(s.invalid(
                    "initial.speed",
                    init.speed,
                    "a speed > 0 m/s for a steering rider",
                ));
            }
        }
    }
    let e = &sc.engine;
    if e.substeps == 0 || e.substeps > 64 {
        return Err(s.invalid("engine.substeps", e.substeps, "1 to 64 substeps"));
    }
    if e.rapier_steps == 0 || e.rapier_steps > 1000 {
        return Err(s.invalid(
            "engine.rapier_steps",
            e.rapier_steps,
            "1 to 1000 rapier steps per dt",
        ));
    }
    if e.stabilization_iterations == 0 || e.stabilization_iterations > 100 {
        return Err(s.invalid(
            "engine.stabilization_iterations",
            e.stabilization_iterations,
            "1 to 100 iterations",
        ));
    }
    // Without friction no wheel rolls and no steer turns the bicycle: no model runs it.
    if !(e.friction.is_finite() && e.friction > 0.0) {
        return Err(s.invalid(
            "engine.friction",
            e.friction,
            "a friction coefficient > 0 (without friction the wheels cannot roll)",
        ));
    }
    if !(e.tyre_crown_radius.is_finite() && e.tyre_crown_radius >= 0.0) {
        return Err(s.invalid(
            "engine.tyre_crown_radius",
            e.tyre_crown_radius,
            "a crown radius >= 0 m",
        ));
    }
    for m in &sc.models.run {
        if !MODEL_NAMES.contains(&m.as_str()) {
            return Err(s.invalid(
                "models.run",
                format!("\"{m}\""),
                format!("model names from {}", MODEL_NAMES.join(", ")),
            ));
        }
    }
    if sc.models.reference == Reference::WhippleNonlinear
        && !sc.models.run.iter().any(|m| m == "whipple_nonlinear")
    {
        return Err(s.invalid(
            "models.reference",
            "\"whipple_nonlinear\"",
            "\"engine\", or \"whipple_nonlinear\" with whipple_nonlinear in models.run",
        ));
    }
    let t = &sc.tolerances;
    for (k, v) in [
        ("tolerances.roll", t.roll),
        ("tolerances.roll_rate", t.roll_rate),
        ("tolerances.steer", t.steer),
        ("tolerances.yaw", t.yaw),
    ] {
        positive(k, v, "a tolerance > 0")?;
    }
    if sc
        .models
        .run
        .iter()
        .enumerate()
        .any(|(i, m)| sc.models.run[..i].contains(m))
    {
        return Err(s.invalid(
            "models.run",
            format!("{:?}", sc.models.run),
            "each model at most once",
        ));
    }
    if let Some(h) = sc.models.replay_horizon {
        check_replay_horizon(h, sc.dt)
            .map_err(|allowed| s.invalid("models.replay_horizon", h, allowed))?;
    }
    if let SteerSpec::Controller(c) = &sc.steer {
        // The rider's filter is stepped with RK4 at dt: stable for w dt below about 2.8.
        if c.filter_frequency * sc.dt > 2.0 {
            return Err(s.invalid(
                "steer.filter_frequency",
                c.filter_frequency,
                format!(
                    "at most 2 / dt = {} rad/s (the filter is stepped at dt)",
                    2.0 / sc.dt
                ),
            ));
        }
    }
    if let Some(le) = sc
        .outputs
        .log_every
        .filter(|le| !(le.is_finite() && *le >= sc.dt && *le <= sc.duration))
    {
        return Err(s.invalid(
            "outputs.log_every",
            le,
            format!(
                "an interval from dt ({}) to the duration ({}) s",
                sc.dt, sc.duration
            ),
        ));
    }
    s.bicycle()?;
    Ok(())
}

/// Resolve a `--bicycle` argument: `scene:NAME|FILE.toml` is the bicycle of a scene (embedded
/// name or TOML file) with its overrides; anything else is a preset name or a
/// BicycleParameters file ([`crate::bicycle::params_file::resolve`]).
pub fn resolve_bicycle_spec(spec: &str) -> anyhow::Result<Bicycle> {
    if let Some(scene) = spec.strip_prefix("scene:") {
        let loaded = LoadedScene::load(scene)?;
        return Ok(loaded.bicycle()?);
    }
    crate::bicycle::params_file::resolve(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locate_key_finds_tables_and_inline_fields() {
        let text = "name = \"x\"\n[initial]\nspeed = 4.0\n\n[steer]\nmode = \"prescribed\"\nsignal = { kind = \"sine\", amplitude = 0.05 }\n";
        assert_eq!(locate_key(text, "name"), Some(1));
        assert_eq!(locate_key(text, "initial.speed"), Some(3));
        assert_eq!(locate_key(text, "steer.signal.amplitude"), Some(7));
    }
}
