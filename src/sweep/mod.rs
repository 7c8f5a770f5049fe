//! Sweeps: run one base scene over a grid of one or two of its numeric fields and map where
//! each analytic model stays within a tolerance of the engine.
//!
//! A sweep file (TOML) names a base scene and one or two axes, each a dotted scene key such as
//! `initial.roll` or `bicycle.overrides.lam` with a range. Every case is made by editing the
//! base scene's parsed TOML value and re-parsing it with [`scene::parse`], so every scene
//! validation applies to every case. Unknown keys are rejected; errors name the file, the line
//! and the key, and say what is allowed.
//!
//! - [`exec`]: running cases in parallel, one atomic JSON file per finished case, `--resume`,
//!   `--shard K/N`.
//! - [`output`]: `cases.csv`, `summary.json` (the validity boundary per model) and the PNGs,
//!   made from the case files alone so that a merged sharded run is byte-identical to a
//!   single run.

pub mod exec;
pub mod output;
pub mod plots;
pub mod record;

use crate::scene::{self, LoadedScene, SceneError, MODEL_NAMES};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Sweeps compiled into the binary: (name, TOML text). Their base scenes are embedded scenes,
/// so they run from any folder.
pub const EMBEDDED_SWEEPS: &[(&str, &str)] = &[
    (
        "small_angle_map",
        include_str!("../../scenes/small_angle_map.toml"),
    ),
    (
        "head_angle_map",
        include_str!("../../scenes/head_angle_map.toml"),
    ),
    (
        "benchmark_kick_map",
        include_str!("../../scenes/benchmark_kick_map.toml"),
    ),
];

/// States a sweep can judge a model by (the keys of [`crate::run::ModelRun::metrics`]).
pub const STATES: [&str; 4] = ["roll", "roll_rate", "steer", "yaw"];

/// Most steps along one axis.
pub const MAX_STEPS: usize = 1000;

/// Most cases in one sweep.
pub const MAX_CASES: usize = 100_000;

/// The sweep file as written (before validation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Short name (the default output folder is `sweep-<name>`).
    pub name: String,
    /// One-line description.
    #[serde(default)]
    pub description: String,
    /// Base scene: a scene file (relative to the sweep file) or an embedded scene name.
    pub scene: String,
    /// Models to judge (default: the base scene's `models.run`).
    pub models: Option<Vec<String>>,
    /// State to judge them by: `roll` (default), `roll_rate`, `steer` or `yaw`.
    #[serde(default = "default_state")]
    pub state: String,
    /// Metric of that state to judge them by.
    #[serde(default)]
    pub metric: Metric,
    /// What the models are measured against: `engine` (default) or `whipple_nonlinear` (the
    /// exact nonlinear model: the small-angle error alone). Either way every case also
    /// measures the engine's own error against whipple_nonlinear, judged as `engine`.
    #[serde(default)]
    pub reference: crate::scene::Reference,
    /// A model is within tolerance in a case when its metric is at most this (default 0.05,
    /// i.e. 5 % for the relative RMS; state units for the absolute metrics).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Fixed edits of the base scene applied to every case, by dotted key (e.g.
    /// `duration = 4.0`, `"models.drive" = "closed_loop"`).
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
    /// The first axis: the boundary is the largest valid value along it.
    pub axis1: AxisSpec,
    /// The optional second axis: one boundary value per value of it.
    pub axis2: Option<AxisSpec>,
}

/// The judged entry that is the engine's own error (against whipple_nonlinear), beside the
/// models.
pub const ENGINE: &str = "engine";

fn default_state() -> String {
    "roll".into()
}

fn default_tolerance() -> f64 {
    0.05
}

/// How a model's error is measured (see [`crate::compare::StateMetrics`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// RMS error over RMS of the engine signal (dimensionless).
    #[default]
    RelativeRms,
    /// RMS error, state units.
    RmsError,
    /// Largest absolute error, state units.
    MaxError,
}

impl Metric {
    /// Name in sweep files and outputs.
    pub fn name(self) -> &'static str {
        match self {
            Metric::RelativeRms => "relative_rms",
            Metric::RmsError => "rms_error",
            Metric::MaxError => "max_error",
        }
    }

    /// This metric of `m`.
    pub fn of(self, m: &crate::compare::StateMetrics) -> f64 {
        match self {
            Metric::RelativeRms => m.relative_rms,
            Metric::RmsError => m.rms_error,
            Metric::MaxError => m.max_error,
        }
    }
}

/// How the values of an axis are spaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    /// Equal steps.
    #[default]
    Linear,
    /// Equal ratios (start and stop > 0).
    Log,
}

/// One axis as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    /// Dotted scene key, e.g. `initial.roll`, `steer.signal.amplitude`, `bicycle.overrides.c`.
    pub key: String,
    /// First value, in the axis unit.
    pub start: f64,
    /// Last value, in the axis unit (> start).
    pub stop: f64,
    /// Number of values, 2 to [`MAX_STEPS`].
    pub steps: usize,
    /// `linear` (default) or `log`.
    #[serde(default)]
    pub spacing: Spacing,
    /// Unit of the axis values, for plots and tables. `deg` also converts to radians for the
    /// scene unless `scale` is given.
    pub unit: Option<String>,
    /// Name for plots (default: the key).
    pub label: Option<String>,
    /// Scene value per axis unit (scene value = axis value x scale). Default 1, or pi/180
    /// when `unit = "deg"`.
    pub scale: Option<f64>,
}

/// A validated axis with its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// Dotted scene key.
    pub key: String,
    /// Name for plots.
    pub label: String,
    /// Unit of the values ("" when none given).
    pub unit: String,
    /// `linear` or `log`.
    pub spacing: Spacing,
    /// Scene value per axis unit.
    pub scale: f64,
    /// The values, in the axis unit, increasing; the first is `start` and the last `stop`
    /// exactly.
    pub values: Vec<f64>,
}

impl Axis {
    /// `label [unit]`, for plot axes.
    pub fn title(&self) -> String {
        if self.unit.is_empty() {
            self.label.clone()
        } else {
            format!("{} [{}]", self.label, self.unit)
        }
    }

    /// `key (unit)`, for CSV headers.
    pub fn column(&self) -> String {
        if self.unit.is_empty() {
            self.key.clone()
        } else {
            format!("{} ({})", self.key, self.unit)
        }
    }
}

/// Everything that determines a sweep's results and outputs (written to `DIR/sweep.json`,
/// repeated in `summary.json`). Holds no path, job count or shard, so that it is the same for
/// every way of running the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// Sweep name.
    pub name: String,
    /// Description.
    pub description: String,
    /// The base scene as the sweep file names it.
    pub scene: String,
    /// The axes (one or two); cases are numbered with axis 1 varying fastest.
    pub axes: Vec<Axis>,
    /// Models judged, in order; the last, `engine`, is the engine's own error against
    /// whipple_nonlinear.
    pub models: Vec<String>,
    /// What the models are measured against.
    #[serde(default)]
    pub reference: crate::scene::Reference,
    /// State judged.
    pub state: String,
    /// Metric judged.
    pub metric: Metric,
    /// Tolerance on the metric.
    pub tolerance: f64,
    /// Fixed scene edits.
    pub set: BTreeMap<String, toml::Value>,
    /// Number of cases.
    pub cases: usize,
    /// bikecheck version that made the results.
    pub version: String,
    /// Hash of all of the above and of the base scene's text: case files and shards of
    /// different sweeps are never mixed.
    pub fingerprint: String,
}

impl Settings {
    /// Axis values of case `index` (axis 1 first), in the axis units.
    pub fn case_values(&self, index: usize) -> Vec<f64> {
        let mut rest = index;
        self.axes
            .iter()
            .map(|a| {
                let n = a.values.len().max(1);
                let v = a.values.get(rest % n).copied().unwrap_or(f64::NAN);
                rest /= n;
                v
            })
            .collect()
    }

    /// Grid position (i1, i2) of case `index` (i2 = 0 for one axis).
    pub fn case_position(&self, index: usize) -> (usize, usize) {
        let n1 = self.axes.first().map_or(1, |a| a.values.len().max(1));
        (index % n1, index / n1)
    }
}

/// A sweep file that cannot be used, located in its file: the same located errors (file,
/// line, key, what is allowed) as a scene file's.
pub type SweepError = SceneError;

/// A loaded, validated sweep: its settings and the base scene.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Everything that determines the results.
    pub settings: Settings,
    /// Where the sweep came from (for messages).
    pub origin: String,
    /// The sweep file's text (for locating keys in messages).
    pub text: String,
    /// The base scene.
    pub base: LoadedScene,
    /// The base scene's TOML with the `set` edits and `models.run` applied.
    table: toml::Table,
}

impl Sweep {
    /// Load a sweep file, or a shipped sweep by name ([`EMBEDDED_SWEEPS`]) when no such file
    /// exists.
    pub fn load(spec: &str) -> Result<Sweep, SweepError> {
        let path = Path::new(spec);
        if !path.exists() {
            let name = spec.trim_end_matches(".toml");
            if let Some((n, text)) = EMBEDDED_SWEEPS.iter().find(|(n, _)| *n == name) {
                return Sweep::parse(text, &format!("<embedded:{n}.toml>"), Path::new("."));
            }
        }
        let text = crate::input::read_to_string(path).map_err(SweepError::Io)?;
        let dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Sweep::parse(&text, spec, &dir)
    }

    /// Parse and validate sweep text. `origin` names the file in messages; a relative base
    /// scene path is taken from `dir`.
    pub fn parse(text: &str, origin: &str, dir: &Path) -> Result<Sweep, SweepError> {
        let file: SweepFile = toml::from_str(text).map_err(|e| SweepError::Parse {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        let bad = |key: &str, value: String, allowed: String| SweepError::Invalid {
            path: origin.to_string(),
            line: scene::locate_key(text, key).unwrap_or(0),
            key: key.to_string(),
            value,
            allowed,
        };
        if file.name.trim().is_empty()
            || !file
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(bad(
                "name",
                format!("\"{}\"", file.name),
                "a non-empty name of letters, digits, '_' or '-' (it names the output folder)"
                    .into(),
            ));
        }
        let base = load_base(&file.scene, dir)
            .map_err(|why| bad("scene", format!("\"{}\"", file.scene), why))?;
        let models = file
            .models
            .clone()
            .unwrap_or_else(|| base.scene.models.run.clone());
        if models.is_empty() {
            return Err(bad(
                "models",
                "[]".into(),
                format!("at least one of {}", MODEL_NAMES.join(", ")),
            ));
        }
        for (i, m) in models.iter().enumerate() {
            if !MODEL_NAMES.contains(&m.as_str()) {
                return Err(bad(
                    "models",
                    format!("\"{m}\""),
                    format!("model names from {}", MODEL_NAMES.join(", ")),
                ));
            }
            if models[..i].contains(m) {
                return Err(bad("models", format!("\"{m}\""), "each model once".into()));
            }
        }
        if !STATES.contains(&file.state.as_str()) {
            return Err(bad(
                "state",
                format!("\"{}\"", file.state),
                format!("one of {}", STATES.join(", ")),
            ));
        }
        if !(file.tolerance.is_finite() && file.tolerance > 0.0) {
            return Err(bad(
                "tolerance",
                file.tolerance.to_string(),
                "a tolerance > 0 (0.05 = 5 % for relative_rms)".into(),
            ));
        }
        let mut axes = vec![resolve_axis(&file.axis1, "axis1", text, origin)?];
        if let Some(a2) = &file.axis2 {
            let a2 = resolve_axis(a2, "axis2", text, origin)?;
            if a2.key == axes[0].key {
                return Err(bad(
                    "axis2.key",
                    format!("\"{}\"", a2.key),
                    "a key other than axis1's".into(),
                ));
            }
            axes.push(a2);
        }
        let cases = axes.iter().map(|a| a.values.len()).product::<usize>();
        if cases > MAX_CASES {
            return Err(bad(
                "axis1.steps",
                cases.to_string(),
                format!("at most {MAX_CASES} cases (axis1.steps x axis2.steps)"),
            ));
        }

        // The base scene's TOML with the fixed edits and the model list applied.
        let mut table: toml::Table = toml::from_str(&base.text).map_err(|e| {
            bad(
                "scene",
                format!("\"{}\"", file.scene),
                format!("the base scene does not parse: {e}"),
            )
        })?;
        for (key, value) in &file.set {
            set_value(&mut table, key, value.clone()).map_err(|why| {
                bad(
                    &format!("set.{key}"),
                    value.to_string(),
                    format!("{why} in the base scene"),
                )
            })?;
        }
        // The scene runs the judged models and, for the engine's own error, the nonlinear one.
        let mut scene_models = models.clone();
        if !scene_models.iter().any(|m| m == "whipple_nonlinear") {
            scene_models.push("whipple_nonlinear".into());
        }
        let run = toml::Value::Array(
            scene_models
                .iter()
                .cloned()
                .map(toml::Value::String)
                .collect(),
        );
        set_value(
            &mut table,
            "models.reference",
            toml::Value::String(file.reference.name().into()),
        )
        .map_err(|why| {
            bad(
                "reference",
                format!("\"{}\"", file.reference.name()),
                format!("{why} in the base scene"),
            )
        })?;
        set_value(&mut table, "models.run", run).map_err(|why| {
            bad(
                "models",
                format!("{models:?}"),
                format!("{why} in the base scene"),
            )
        })?;
        for a in &axes {
            let existing = get_value(&table, &a.key);
            if let Some(v) = existing {
                if !(v.is_float() || v.is_integer()) {
                    let which = if Some(a) == axes.first() {
                        "axis1"
                    } else {
                        "axis2"
                    };
                    return Err(bad(
                        &format!("{which}.key"),
                        format!("\"{}\"", a.key),
                        format!("a numeric scene field (the base scene has {v} there)"),
                    ));
                }
            }
        }

        let mut models = models;
        models.push(ENGINE.into());
        let mut settings = Settings {
            name: file.name.clone(),
            description: file.description.clone(),
            scene: file.scene.clone(),
            axes,
            models,
            reference: file.reference,
            state: file.state.clone(),
            metric: file.metric,
            tolerance: file.tolerance,
            set: file.set.clone(),
            cases,
            version: env!("CARGO_PKG_VERSION").to_string(),
            fingerprint: String::new(),
        };
        settings.fingerprint = fingerprint(&settings, &base.text);
        let sweep = Sweep {
            settings,
            origin: origin.to_string(),
            text: text.to_string(),
            base,
            table,
        };
        sweep.check_cases()?;
        Ok(sweep)
    }

    /// Number of cases.
    pub fn case_count(&self) -> usize {
        self.settings.cases
    }

    /// The scene of case `index`: the base scene with the `set` edits and the case's axis
    /// values, re-parsed and validated.
    pub fn case_scene(&self, index: usize) -> Result<LoadedScene, SceneError> {
        let values = self.settings.case_values(index);
        let mut table = self.table.clone();
        let mut edits = Vec::new();
        for (a, v) in self.settings.axes.iter().zip(&values) {
            let si = v * a.scale;
            let value = numeric_like(get_value(&table, &a.key), si);
            edits.push(format!("{} = {}", a.key, value));
            set_value(&mut table, &a.key, value).map_err(|why| SceneError::Invalid {
                path: self.base.origin.clone(),
                line: 0,
                key: a.key.clone(),
                value: si.to_string(),
                allowed: why,
            })?;
        }
        let text = toml::to_string(&table).map_err(|e| SceneError::Parse {
            path: self.base.origin.clone(),
            message: e.to_string(),
        })?;
        let origin = format!("{} [{}]", self.base.origin, edits.join(", "));
        // Quiet: a case's lines are those of generated text; check_plausible reports the
        // cases once, at the sweep file's axis.
        scene::parse_with(
            &text,
            &origin,
            &self.base.base_dir,
            scene::Plausibility::Quiet,
        )
    }

    /// What no real bicycle has in the cases (the `set` edits and the axes' values; the base
    /// scene's own values were warned about when it loaded): a warning per key on stderr,
    /// located at the axis or `set` key of the sweep file, with how many cases have it; with
    /// `strict`, the first such key (or one of the base scene's) is an error instead.
    pub fn check_plausible(&self, strict: bool) -> Result<(), SweepError> {
        if strict {
            self.base.check_plausible(scene::Plausibility::Refuse)?;
        }
        // Key -> (number of cases, the first case's warning).
        let mut found: BTreeMap<String, (usize, scene::SceneWarning)> = BTreeMap::new();
        for index in 0..self.case_count() {
            for w in self.case_scene(index)?.implausible()? {
                found.entry(w.key.clone()).or_insert((0, w)).0 += 1;
            }
        }
        for (key, (count, w)) in found {
            let which = self
                .settings
                .axes
                .iter()
                .position(|a| key_matches(&a.key, &key))
                .map(|i| {
                    (
                        format!("{}.key", ["axis1", "axis2"][i.min(1)]),
                        format!("\"{key}\""),
                    )
                })
                .or_else(|| {
                    let set = self.settings.set.keys().find(|k| key_matches(k, &key))?;
                    Some((format!("set.{set}"), self.settings.set[set].to_string()))
                });
            // Neither an axis nor `set`: the base scene's own value, warned about already.
            let Some((at, value)) = which else { continue };
            let text = format!(
                "{count} of {} cases: {} (the first: {})",
                self.case_count(),
                w.text,
                w.path
            );
            if strict {
                return Err(SweepError::Invalid {
                    path: self.origin.clone(),
                    line: locate(&self.text, &at),
                    key: at,
                    value,
                    allowed: format!("{text} (--strict refuses what no real bicycle has)"),
                });
            }
            crate::bicycle::print_once(
                "warning",
                &format!(
                    "{}:{}: key '{at}' = {value}: {text}; the models run them as given (--strict refuses them)",
                    self.origin,
                    locate(&self.text, &at)
                ),
            );
        }
        Ok(())
    }

    /// Check that the base scene with the `set` edits is valid (the error points at the
    /// `set` key the scene complains about), then that every case makes a valid scene, so
    /// that a bad range fails before anything runs (the error points at the axis).
    fn check_cases(&self) -> Result<(), SweepError> {
        let text = toml::to_string(&self.table).unwrap_or_default();
        let quiet = scene::Plausibility::Quiet;
        if let Err(e) = scene::parse_with(&text, &self.base.origin, &self.base.base_dir, quiet) {
            let named = complaint_key(&e);
            let key = self
                .settings
                .set
                .keys()
                .find(|k| named.as_deref().is_some_and(|n| key_matches(k, n)))
                .map_or_else(|| "set".to_string(), |k| format!("set.{k}"));
            let value = self
                .settings
                .set
                .get(key.trim_start_matches("set."))
                .map_or_else(|| "(table)".to_string(), |v| v.to_string());
            return Err(SweepError::Invalid {
                path: self.origin.clone(),
                line: locate(&self.text, &key),
                key,
                value,
                allowed: format!(
                    "the base scene {} must stay valid: {}",
                    self.base.origin,
                    complaint(&e)
                ),
            });
        }
        for index in 0..self.case_count() {
            if let Err(e) = self.case_scene(index) {
                let values = self.settings.case_values(index);
                let named = complaint_key(&e);
                let i = self
                    .settings
                    .axes
                    .iter()
                    .position(|a| named.as_deref().is_some_and(|n| key_matches(&a.key, n)))
                    .unwrap_or(0);
                let which = ["axis1", "axis2"][i.min(1)];
                let a = &self.settings.axes[i];
                let at = format!("{}{}", output::fmt_num(values[i]), unit_suffix(&a.unit));
                return Err(SweepError::Invalid {
                    path: self.origin.clone(),
                    line: locate(&self.text, &format!("{which}.key")),
                    key: format!("{which}.key"),
                    value: format!("\"{}\" at {at}", a.key),
                    allowed: format!("every case must be a valid scene: {}", complaint(&e)),
                });
            }
        }
        Ok(())
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// Line of a dotted key in the sweep file (0 when absent), or of the table it would be in.
fn locate(text: &str, key: &str) -> usize {
    scene::locate_key(text, key).unwrap_or(0)
}

/// What a case's scene says is wrong, without its line numbers (they are lines of the
/// generated case text, not of any file): `key 'initial.speed' = 80: a forward speed from 0
/// to 50 m/s`, or toml's last line such as "unknown field `rol`, expected one of ...".
fn complaint(e: &SceneError) -> String {
    match e {
        SceneError::Invalid {
            key,
            value,
            allowed,
            ..
        } => format!("key '{key}' = {value}: {allowed}"),
        SceneError::Parse { message, .. } => message
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or(message)
            .trim()
            .to_string(),
        other => other.to_string(),
    }
}

/// The scene key a case's scene error names: the dotted key of an invalid value, the field
/// of an unknown or mistyped one (last segment only), or the bicycle parameter in
/// `bicycle (lam)`.
fn complaint_key(e: &SceneError) -> Option<String> {
    match e {
        SceneError::Invalid { key, .. } => {
            if let Some(inner) = key.strip_prefix("bicycle (") {
                let field = inner.split([' ', ')']).next().unwrap_or(inner);
                Some(format!("bicycle.overrides.{field}"))
            } else {
                Some(key.clone())
            }
        }
        SceneError::Parse { message, .. } => {
            // toml: "unknown field `rol`, ..." or the snippet line "13 | rol = 0.03".
            let tick = message.split('`').nth(1).map(str::to_string);
            tick.or_else(|| {
                message
                    .lines()
                    .find_map(|l| l.split_once('|').map(|(_, r)| r.trim().to_string()))
                    .and_then(|r| r.split('=').next().map(|k| k.trim().to_string()))
            })
        }
        _ => None,
    }
}

/// Whether `ours` (a full dotted key) is the key `named` by a scene error (full, or its last
/// segment only).
fn key_matches(ours: &str, named: &str) -> bool {
    ours == named || (!named.contains('.') && ours.rsplit('.').next() == Some(named))
}

/// The base scene: a file relative to the sweep file's folder, else an embedded scene.
fn load_base(spec: &str, dir: &Path) -> Result<LoadedScene, String> {
    let path = dir.join(spec);
    if path.is_file() {
        return LoadedScene::load(&path.to_string_lossy()).map_err(|e| e.to_string());
    }
    if let Some(s) = LoadedScene::embedded(spec.trim_end_matches(".toml")) {
        return s.map_err(|e| e.to_string());
    }
    let names: Vec<&str> = scene::EMBEDDED.iter().map(|(n, _)| *n).collect();
    Err(format!(
        "a scene file (relative to the sweep file's folder, {}) or an embedded scene: {}",
        dir.display(),
        names.join(", ")
    ))
}

/// Validate an axis and compute its values.
fn resolve_axis(a: &AxisSpec, name: &str, text: &str, origin: &str) -> Result<Axis, SweepError> {
    let bad = |key: &str, value: String, allowed: &str| SweepError::Invalid {
        path: origin.to_string(),
        line: scene::locate_key(text, &format!("{name}.{key}")).unwrap_or(0),
        key: format!("{name}.{key}"),
        value,
        allowed: allowed.to_string(),
    };
    if a.key.is_empty()
        || a.key.split('.').any(|s| {
            s.is_empty()
                || !s
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        })
    {
        return Err(bad(
            "key",
            format!("\"{}\"", a.key),
            "a dotted scene key such as initial.roll or bicycle.overrides.lam",
        ));
    }
    for (k, v) in [("start", a.start), ("stop", a.stop)] {
        if !v.is_finite() {
            return Err(bad(k, v.to_string(), "a finite number"));
        }
    }
    if !(a.stop > a.start) {
        return Err(bad("stop", a.stop.to_string(), "a value > start"));
    }
    if !(2..=MAX_STEPS).contains(&a.steps) {
        return Err(bad(
            "steps",
            a.steps.to_string(),
            &format!("2 to {MAX_STEPS} values"),
        ));
    }
    if a.spacing == Spacing::Log && a.start <= 0.0 {
        return Err(bad(
            "start",
            a.start.to_string(),
            "a start > 0 for spacing = \"log\"",
        ));
    }
    let unit = a.unit.clone().unwrap_or_default();
    let scale = match a.scale {
        Some(s) => s,
        None if unit == "deg" => std::f64::consts::PI / 180.0,
        None => 1.0,
    };
    if !(scale.is_finite() && scale != 0.0) {
        return Err(bad("scale", scale.to_string(), "a finite, non-zero factor"));
    }
    Ok(Axis {
        key: a.key.clone(),
        label: a.label.clone().unwrap_or_else(|| a.key.clone()),
        unit,
        spacing: a.spacing,
        scale,
        values: axis_values(a.start, a.stop, a.steps, a.spacing),
    })
}

/// `steps` values from `start` to `stop` (both exact), equally spaced or in equal ratios.
pub fn axis_values(start: f64, stop: f64, steps: usize, spacing: Spacing) -> Vec<f64> {
    if steps < 2 {
        return vec![start];
    }
    let last = (steps - 1) as f64;
    (0..steps)
        .map(|k| {
            if k == 0 {
                start
            } else if k == steps - 1 {
                stop
            } else {
                let t = k as f64 / last;
                round_sig(match spacing {
                    Spacing::Linear => start + t * (stop - start),
                    Spacing::Log => start * (stop / start).powf(t),
                })
            }
        })
        .collect()
}

/// `v` rounded to 12 significant digits, so that 1 + 5 x 5.8 / 5 prints as 6.8 rather than
/// 6.800000000000001 in tables (far below any physical resolution).
fn round_sig(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// The value at a dotted key of a TOML table, if present.
fn get_value<'a>(table: &'a toml::Table, dotted: &str) -> Option<&'a toml::Value> {
    let mut parts = dotted.split('.');
    let mut cur = table.get(parts.next()?)?;
    for p in parts {
        cur = cur.as_table()?.get(p)?;
    }
    Some(cur)
}

/// Set the value at a dotted key, creating missing tables; fails (saying why) when a prefix
/// of the key is a value rather than a table.
fn set_value(table: &mut toml::Table, dotted: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = dotted.split('.').collect();
    let Some((last, prefix)) = parts.split_last() else {
        return Err("an empty key".into());
    };
    let mut cur = table;
    for (i, p) in prefix.iter().enumerate() {
        let entry = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if !entry.is_table() {
            return Err(format!(
                "'{}' is not a table (it is {})",
                parts[..=i].join("."),
                entry_kind(entry)
            ));
        }
        let Some(t) = entry.as_table_mut() else {
            return Err(format!("'{}' is not a table", parts[..=i].join(".")));
        };
        cur = t;
    }
    cur.insert(last.to_string(), value);
    Ok(())
}

fn entry_kind(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

/// A TOML number for `v`: an integer where the base scene has an integer field (such as
/// `engine.substeps`) and `v` is whole, a float otherwise (the scene then says what it wants).
fn numeric_like(existing: Option<&toml::Value>, v: f64) -> toml::Value {
    match existing {
        Some(toml::Value::Integer(_)) if v.fract() == 0.0 && v.abs() < 9.0e15 => {
            toml::Value::Integer(v as i64)
        }
        _ => toml::Value::Float(v),
    }
}

/// FNV-1a 64-bit hash of the settings (fingerprint field empty) and the base scene's text, as
/// 16 hex digits. Stable across runs and machines (unlike `std`'s hasher).
fn fingerprint(settings: &Settings, base_text: &str) -> String {
    let mut s = settings.clone();
    s.fingerprint.clear();
    let json = serde_json::to_string(&s).unwrap_or_default();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in json.bytes().chain([0u8]).chain(base_text.bytes()) {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Which part of the cases a process runs: `--shard K/N` runs the cases whose index `i`
/// (0-based) has `i mod N == K - 1`. K is 1-based, from 1 to N, like Slurm's
/// `$SLURM_ARRAY_TASK_ID` with `--array=1-N`. Round-robin, so that every shard gets cases
/// from all over the grid and shards take about the same time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 1 to `count`.
    pub index: usize,
    /// Number of shards, >= 1.
    pub count: usize,
}

impl Shard {
    /// Whether case `case` (0-based) belongs to this shard.
    pub fn contains(&self, case: usize) -> bool {
        self.count > 0 && case % self.count + 1 == self.index
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || {
            format!("'{s}': expected K/N with 1 <= K <= N, e.g. 3/8 (K is 1-based, like $SLURM_ARRAY_TASK_ID with --array=1-N)")
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if n == 0 || k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { index: k, count: n })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// `bikecheck sweep`: run a sweep and write its outputs.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// Sweep file (TOML), or a shipped sweep: small_angle_map, head_angle_map,
    /// benchmark_kick_map.
    pub sweep: String,
    /// Output folder (default: sweep-<name> in the current folder). Finished cases go to
    /// DIR/cases/, one JSON file each.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Cases run at once (default: the number of cores).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=1024))]
    pub jobs: Option<u16>,
    /// Run only the K-th of N shards (K from 1 to N, e.g. $SLURM_ARRAY_TASK_ID/N), writing its
    /// cases only; `bikecheck merge` then makes the outputs.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Skip the cases already finished in DIR (after an interruption).
    #[arg(long)]
    pub resume: bool,
    /// Also write a Rerun recording of the maps and boundary curves.
    #[arg(long, value_name = "FILE")]
    pub rrd: Option<PathBuf>,
    /// Refuse cases with what no real bicycle has (a trail of 5 m, g = 1e-300, ...; the
    /// README lists the ranges) instead of warning about them.
    #[arg(long)]
    pub strict: bool,
}

/// `bikecheck merge`: combine the case files of shards into the sweep's outputs.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// Output folders of the shards (each with sweep.json and cases/).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Where to write cases.csv, summary.json and the PNGs (default: the first DIR).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also write a Rerun recording of the maps and boundary curves.
    #[arg(long, value_name = "FILE")]
    pub rrd: Option<PathBuf>,
}

/// Run `bikecheck sweep`; returns the exit code (0: every case of the shard finished).
pub fn cmd_sweep(args: SweepArgs) -> anyhow::Result<i32> {
    let sweep = Sweep::load(&args.sweep)?;
    sweep.check_plausible(args.strict)?;
    if let Some(p) = &args.rrd {
        crate::record::check_output_path(p)?;
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("sweep-{}", sweep.settings.name)));
    let jobs = args.jobs.map(usize::from).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    // One writer per folder: a second sweep on the same --out is refused at once, not after
    // both have run every case. The shards of one sweep share the folder, each its own part.
    let _lock = lock_output_folder(&out, args.shard)?;
    let opts = exec::ExecOptions {
        out: out.clone(),
        jobs,
        shard: args.shard,
        resume: args.resume,
        progress: true,
    };
    let done = exec::execute(&sweep, &opts)?;
    eprintln!("{}", done.describe());
    if done.case_errors > 0 {
        eprintln!(
            "warning: {} case(s) could not be run (see the error column of cases.csv)",
            done.case_errors
        );
    }
    match args.shard {
        Some(s) if s.count > 1 => {
            eprintln!(
                "shard {s} finished; when every shard has, run `bikecheck merge {}`",
                out.display()
            );
        }
        _ => {
            let written = output::finish(std::slice::from_ref(&out), &out)?;
            report_written(&written, &out, args.rrd.as_deref())?;
        }
    }
    Ok(0)
}

/// Run `bikecheck merge`; returns the exit code.
pub fn cmd_merge(args: MergeArgs) -> anyhow::Result<i32> {
    let out = args
        .out
        .clone()
        .or_else(|| args.dirs.first().cloned())
        .unwrap_or_else(|| PathBuf::from("."));
    if let Some(p) = &args.rrd {
        crate::record::check_output_path(p)?;
    }
    let _lock = lock_output_folder(&out, None)?;
    let written = output::finish(&args.dirs, &out)?;
    report_written(&written, &out, args.rrd.as_deref())?;
    Ok(0)
}

/// Create `out` and lock it: exclusively for a whole sweep or a merge, shared (with this
/// shard's part exclusive) for a shard.
fn lock_output_folder(
    out: &Path,
    shard: Option<Shard>,
) -> anyhow::Result<crate::output::FolderLock> {
    use crate::output::{FolderLock, FolderUse};
    std::fs::create_dir_all(out)
        .map_err(|e| anyhow::anyhow!("--out {}: cannot create the folder: {e}", out.display()))?;
    match shard {
        Some(s) if s.count > 1 => {
            let part = format!("shard-{}-of-{}", s.index, s.count);
            FolderLock::acquire(out, FolderUse::Shared, Some(&part))
        }
        _ => FolderLock::acquire(out, FolderUse::Exclusive, None),
    }
}

/// Print the boundary table and the files written; write the recording when asked.
fn report_written(written: &output::Written, out: &Path, rrd: Option<&Path>) -> anyhow::Result<()> {
    crate::out!("{}", written.boundary_table);
    // The table is the data on stdout; what was written is human text, on stderr.
    for f in &written.files {
        eprintln!("wrote {}", f.display());
    }
    if let Some(p) = rrd {
        let bytes = record::record_sweep(written, out, p)?;
        eprintln!(
            "wrote {} ({bytes} bytes): open it with `rerun {}`",
            p.display(),
            p.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_values_hit_both_ends() {
        let v = axis_values(0.5, 40.0, 5, Spacing::Linear);
        assert_eq!(v.len(), 5);
        assert_eq!(v[0], 0.5);
        assert_eq!(v[4], 40.0);
        let l = axis_values(0.01, 1.0, 3, Spacing::Log);
        assert_eq!(l[0], 0.01);
        assert!((l[1] - 0.1).abs() < 1e-15);
        assert_eq!(l[2], 1.0);
    }

    #[test]
    fn shards_partition_the_cases() {
        let shards: Vec<Shard> = (1..=3).map(|k| Shard { index: k, count: 3 }).collect();
        for case in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.contains(case)).count(), 1);
        }
        assert!("0/3".parse::<Shard>().is_err());
        assert!("4/3".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
        assert_eq!("2/3".parse::<Shard>(), Ok(Shard { index: 2, count: 3 }));
    }

    #[test]
    fn set_value_creates_tables_and_refuses_values() {
        let mut t: toml::Table = toml::from_str("a = 1\n[b]\nc = 2.0\n").unwrap();
        set_value(&mut t, "b.d.e", toml::Value::Float(3.0)).unwrap();
        assert_eq!(get_value(&t, "b.d.e"), Some(&toml::Value::Float(3.0)));
        assert!(set_value(&mut t, "a.x", toml::Value::Float(1.0)).is_err());
    }
}
