//! Import of BicycleParameters parameter files (`<Name>Benchmark.txt`).
//!
//! The format (J.K. Moore's BicycleParameters, `data/bicycles/<Name>/Parameters/`): one
//! parameter a line, `name = value` or `name = value+/-uncertainty`, names from
//! [`PARAMETER_KEYS`], SI units, the benchmark's axes. Blank lines and lines starting with `#`
//! are skipped. Every one of the 26 names must appear exactly once; an unknown or missing name
//! is an error that names it.

use super::{presets, Bicycle, PARAMETER_KEYS};
use std::collections::BTreeMap;
use std::path::Path;

/// Why a parameter file was rejected.
#[derive(Debug, thiserror::Error)]
pub enum ParamsFileError {
    /// The file could not be read.
    #[error("{path}: cannot read")]
    Io {
        /// File path.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// A line is not of the form `name = value[+/-uncertainty]`, or a name is unknown or
    /// repeated.
    #[error("{path}:{line}: {message}")]
    Line {
        /// File path.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// Some parameters were never given.
    #[error("{path}: missing parameter(s): {}", missing.join(", "))]
    Missing {
        /// File path.
        path: String,
        /// The names that are missing.
        missing: Vec<String>,
    },
    /// The numbers parse but describe an impossible bicycle.
    #[error("{path}: {source}")]
    Invalid {
        /// File path.
        path: String,
        /// The validation failure.
        source: super::ParameterError,
    },
}

/// A parsed parameter file: the bicycle (nominal values) and each parameter's stated
/// uncertainty (zero where none was given).
#[derive(Debug, Clone)]
pub struct ParameterFile {
    /// The bicycle at the nominal values.
    pub bicycle: Bicycle,
    /// Standard uncertainty of each parameter, by key, in its SI unit.
    pub uncertainty: BTreeMap<String, f64>,
}

/// Parse the text of a BicycleParameters `*Benchmark.txt` file. `path` is used in messages
/// and, stripped of a `Benchmark.txt` suffix, as the bicycle's name.
pub fn parse(text: &str, path: &str) -> Result<ParameterFile, ParamsFileError> {
    let line_err = |line: usize, message: String| ParamsFileError::Line {
        path: path.to_string(),
        line,
        message,
    };
    let mut values: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let Some((name, rhs)) = line.split_once('=') else {
            return Err(line_err(
                n,
                format!("expected 'name = value[+/-uncertainty]', found '{line}'"),
            ));
        };
        let name = name.trim();
        if !PARAMETER_KEYS.contains(&name) {
            return Err(line_err(
                n,
                format!(
                    "unknown parameter '{name}' (allowed: {})",
                    PARAMETER_KEYS.join(", ")
                ),
            ));
        }
        let (value_text, unc_text) = match rhs.split_once("+/-") {
            Some((v, u)) => (v.trim(), Some(u.trim())),
            None => (rhs.trim(), None),
        };
        let number = |s: &str, what: &str| -> Result<f64, ParamsFileError> {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| line_err(n, format!("{name}: {what} '{s}' is not a finite number")))
        };
        let value = number(value_text, "value")?;
        let unc = match unc_text {
            Some(u) => number(u, "uncertainty")?,
            None => 0.0,
        };
        if values.insert(name.to_string(), (value, unc)).is_some() {
            return Err(line_err(n, format!("parameter '{name}' given twice")));
        }
    }
    let missing: Vec<String> = PARAMETER_KEYS
        .iter()
        .filter(|k| !values.contains_key(**k))
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(ParamsFileError::Missing {
            path: path.to_string(),
            missing,
        });
    }
    let mut bicycle = presets::benchmark();
    bicycle.name = bicycle_name(path);
    let mut uncertainty = BTreeMap::new();
    for (key, (value, unc)) in values {
        bicycle.set(&key, value).expect("key checked above");
        uncertainty.insert(key, unc);
    }
    bicycle
        .validate()
        .map_err(|source| ParamsFileError::Invalid {
            path: path.to_string(),
            source,
        })?;
    Ok(ParameterFile {
        bicycle,
        uncertainty,
    })
}

/// Read and parse a parameter file from disk.
pub fn load(path: &Path) -> Result<ParameterFile, ParamsFileError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ParamsFileError::Io {
        path: shown.clone(),
        source,
    })?;
    parse(&text, &shown)
}

fn bicycle_name(path: &str) -> String {
    let file = Path::new(path)
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.to_string());
    let stem = file.strip_suffix(".txt").unwrap_or(&file);
    let name = stem.strip_suffix("Benchmark").unwrap_or(stem);
    if name.is_empty() {
        stem.to_string()
    } else {
        name.to_string()
    }
}

/// Render `b` in the BicycleParameters format (no uncertainties), so that files round-trip.
pub fn to_text(b: &Bicycle) -> String {
    let mut s = String::new();
    for key in PARAMETER_KEYS {
        let v = b.get(key).expect("every key exists");
        s.push_str(&format!("{key} = {v:?}+/-0.0\n"));
    }
    s
}

/// Resolve `--bicycle NAME|FILE`: a preset name, or a path to a BicycleParameters file.
pub fn resolve(spec: &str) -> anyhow::Result<Bicycle> {
    if let Some(b) = presets::by_name(spec) {
        return Ok(b);
    }
    let path = Path::new(spec);
    if path.exists() {
        return Ok(load(path)?.bicycle);
    }
    anyhow::bail!(
        "unknown bicycle '{spec}': not a preset ({}) and no such file",
        presets::PRESET_NAMES.join(", ")
    )
}
