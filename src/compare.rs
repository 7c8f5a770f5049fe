//! How far a model is from the engine: error metrics on a common time grid, and the residual
//! audit of Huang's equations along the engine's trajectory. Pure functions on slices.

use serde::Serialize;

/// Error metrics of one state of one model against the engine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StateMetrics {
    /// Root-mean-square error, state units.
    pub rms_error: f64,
    /// Largest absolute error, state units.
    pub max_error: f64,
    /// RMS error divided by the RMS of the engine signal (dimensionless).
    pub relative_rms: f64,
    /// First time the absolute error exceeds the tolerance, s (None: never).
    pub divergence_time: Option<f64>,
}

/// Root mean square of the finite values of `x` (NaN if none).
pub fn rms(x: &[f64]) -> f64 {
    let (sum, n) = x
        .iter()
        .filter(|v| v.is_finite())
        .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    }
}

/// Compare `model` to `reference` sample by sample over their common length.
pub fn compare(time: &[f64], reference: &[f64], model: &[f64], tolerance: f64) -> StateMetrics {
    let n = time.len().min(reference.len()).min(model.len());
    let err: Vec<f64> = (0..n).map(|k| model[k] - reference[k]).collect();
    let max_error = err.iter().fold(0.0f64, |m, e| {
        if e.is_finite() {
            m.max(e.abs())
        } else {
            f64::INFINITY
        }
    });
    let divergence_time = (0..n)
        .find(|&k| !(err[k].abs() <= tolerance))
        .map(|k| time[k]);
    let rms_error = rms(&err);
    let scale = rms(&reference[..n]);
    StateMetrics {
        rms_error,
        max_error,
        relative_rms: if scale > 0.0 {
            rms_error / scale
        } else {
            f64::NAN
        },
        divergence_time,
    }
}

/// A residual of an equation along a trajectory: the sum of its terms at each sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Residual {
    /// Residual at each sample, N m.
    #[serde(skip)]
    pub values: Vec<f64>,
    /// RMS of the residual, N m.
    pub rms: f64,
    /// RMS of each term, N m (same order as the equation's terms).
    pub term_rms: Vec<f64>,
    /// RMS of the residual divided by the RMS of the largest term: 0 = the equation holds,
    /// about 1 = it does not describe the motion at all.
    pub relative_rms: f64,
}

/// Residual of an equation whose terms are given per sample.
pub fn residual<const K: usize>(terms: &[[f64; K]]) -> Residual {
    let values: Vec<f64> = terms.iter().map(|t| t.iter().sum()).collect();
    let term_rms: Vec<f64> = (0..K)
        .map(|i| rms(&terms.iter().map(|t| t[i]).collect::<Vec<_>>()))
        .collect();
    let largest = term_rms.iter().cloned().fold(0.0f64, f64::max);
    let r = rms(&values);
    Residual {
        relative_rms: if largest > 0.0 { r / largest } else { f64::NAN },
        rms: r,
        term_rms,
        values,
    }
}

/// Central differences of `x` sampled every `dt` (one-sided at the ends).
pub fn derivative(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|k| match (k, n) {
            (_, 0 | 1) => 0.0,
            (0, _) => (x[1] - x[0]) / dt,
            (k, n) if k == n - 1 => (x[k] - x[k - 1]) / dt,
            (k, _) => (x[k + 1] - x[k - 1]) / (2.0 * dt),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_a_known_offset() {
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.1).collect();
        let r: Vec<f64> = t.iter().map(|t| t.sin()).collect();
        let m: Vec<f64> = t
            .iter()
            .map(|&t| t.sin() + if t >= 5.0 { 0.2 } else { 0.0 })
            .collect();
        let s = compare(&t, &r, &m, 0.1);
        assert!((s.max_error - 0.2).abs() < 1e-12);
        assert_eq!(s.divergence_time, Some(t[50]));
        assert!((s.rms_error - (0.04f64 * 0.5).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn residual_of_a_balanced_equation_is_zero() {
        let terms: Vec<[f64; 2]> = (0..10).map(|k| [k as f64, -(k as f64)]).collect();
        let r = residual(&terms);
        assert_eq!(r.relative_rms, 0.0);
        let terms: Vec<[f64; 2]> = (0..10).map(|_| [0.0, 3.0]).collect();
        assert!((residual(&terms).relative_rms - 1.0).abs() < 1e-15);
    }

    #[test]
    fn derivative_of_a_quadratic_is_exact_inside() {
        let x: Vec<f64> = (0..10).map(|k| (k as f64 * 0.1).powi(2)).collect();
        let d = derivative(&x, 0.1);
        assert!((d[5] - 1.0).abs() < 1e-12);
    }
}
