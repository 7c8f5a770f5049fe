//! Model-free identification of continuous-time eigenvalues from sampled multichannel
//! signals: a least-squares fit of a vector linear recurrence in delay coordinates (a
//! vector autoregression, equivalently dynamic mode decomposition on the delay-embedded
//! signal; see e.g. Ljung, "System Identification", 2nd ed., section 4.2, and Tu et al.
//! 2014, "On dynamic mode decomposition: theory and applications", J. Comput. Dyn. 1).
//!
//! With channels `y_k` (m values each, sampled every `h` seconds) and order `p`, the fit is
//!
//! ```text
//! y_k = A_1 y_(k-1) + A_2 y_(k-2) + ... + A_p y_(k-p),   k = p .. N-1
//! ```
//!
//! for the m x m matrices `A_i`, in least squares (SVD, columns normalised). The `m p`
//! eigenvalues `z` of the block companion matrix of the `A_i` are the discrete-time modes,
//! and `s = ln(z) / h` the continuous-time eigenvalues (1/s). For signals that are the
//! outputs of an n = m p dimensional linear system whose observability matrix from `p`
//! consecutive samples is invertible, the recurrence is exact, so noise-free data give the
//! eigenvalues to rounding.

use crate::analytic::whipple::eigen::sort_eigenvalues;
use crate::analytic::whipple::Complex;
use nalgebra::{DMatrix, Schur};

/// Why an identification failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// The arguments are out of range (named, with the value and what is allowed).
    #[error("identification: {what} = {value} is not allowed: {allowed}")]
    InvalidInput {
        /// The argument.
        what: String,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: String,
    },
    /// Too few samples for the number of unknowns.
    #[error(
        "identification: {samples} samples of {channels} channels cannot fit an order-{order} \
         recurrence: at least {needed} samples are needed"
    )]
    TooShort {
        /// Samples given.
        samples: usize,
        /// Channels.
        channels: usize,
        /// Recurrence order.
        order: usize,
        /// Samples needed.
        needed: usize,
    },
    /// A sample is NaN or infinite.
    #[error("identification: sample {index} of channel {channel} is not finite ({value})")]
    NonFinite {
        /// Sample index.
        index: usize,
        /// Channel index.
        channel: usize,
        /// Its value.
        value: f64,
    },
    /// The regression is rank deficient: the signal does not excite `m p` modes.
    #[error(
        "identification: the delay-coordinate regression has rank {rank} < {unknowns} \
         (the signal excites fewer modes than the model order asks for)"
    )]
    RankDeficient {
        /// Numerical rank found.
        rank: usize,
        /// Columns of the regression (m p).
        unknowns: usize,
    },
    /// The eigenvalue computation (Schur decomposition) did not converge.
    #[error("identification: the companion matrix's Schur decomposition did not converge")]
    Eigen,
}

/// Result of [`fit_recurrence`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Identified {
    /// Continuous-time eigenvalues `s = ln(z) / h`, 1/s, sorted by real part then imaginary
    /// part (a conjugate pair as `re - i w, re + i w`).
    pub eigenvalues: Vec<Complex>,
    /// Discrete-time eigenvalues z of the companion matrix, in the same order.
    pub discrete: Vec<Complex>,
    /// RMS of the one-step prediction residual over the RMS of the predicted samples
    /// (dimensionless): a fit diagnostic, about 1e-16 for exact data.
    pub relative_residual: f64,
    /// Ratio of the largest to the smallest singular value of the normalised regression.
    pub condition: f64,
}

/// Relative singular-value threshold below which the regression is called rank deficient.
pub const RANK_TOLERANCE: f64 = 1e-13;

/// Fit `y_k = sum_i A_i y_(k-i)` (order `order`) by least squares to `samples` (one `[f64;
/// M]`-like row of `channels` values per sample, all rows the same length), sampled every
/// `h` seconds, and return the continuous-time eigenvalues of the recurrence.
///
/// Errors: `h` not positive and finite, `order` or `channels` zero, rows of different
/// lengths, a non-finite sample, fewer samples than unknowns (at least `channels * order +
/// order + 1` samples are required), a rank-deficient regression, or a Schur decomposition
/// that does not converge.
pub fn fit_recurrence(
    samples: &[Vec<f64>],
    h: f64,
    order: usize,
) -> Result<Identified, IdentifyError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(IdentifyError::InvalidInput {
            what: "sample period h (s)".into(),
            value: h,
            allowed: "a finite positive period".into(),
        });
    }
    let m = samples.first().map_or(0, Vec::len);
    if order == 0 || m == 0 {
        return Err(IdentifyError::InvalidInput {
            what: if order == 0 { "order" } else { "channels" }.into(),
            value: 0.0,
            allowed: "at least 1".into(),
        });
    }
    if let Some(k) = samples.iter().position(|r| r.len() != m) {
        return Err(IdentifyError::InvalidInput {
            what: format!("channels in sample {k}"),
            value: samples[k].len() as f64,
            allowed: format!("{m} channels, as in sample 0"),
        });
    }
    for (index, row) in samples.iter().enumerate() {
        if let Some((channel, &value)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(IdentifyError::NonFinite {
                index,
                channel,
                value,
            });
        }
    }
    let n = m * order;
    // Rows of the regression: one per predicted sample and channel-independent; at least as
    // many rows as unknowns per output (n), plus one so that the fit is overdetermined.
    let needed = order + n + 1;
    if samples.len() < needed {
        return Err(IdentifyError::TooShort {
            samples: samples.len(),
            channels: m,
            order,
            needed,
        });
    }
    let rows = samples.len() - order;
    // Regressor phi_k = [y_(k-1); ...; y_(k-p)], target y_k.
    let phi = DMatrix::from_fn(rows, n, |r, c| samples[r + order - 1 - c / m][c % m]);
    let target = DMatrix::from_fn(rows, m, |r, c| samples[r + order][c]);
    // Normalise the columns so that the rank test and the conditioning do not depend on the
    // channels' units.
    let scale: Vec<f64> = (0..n)
        .map(|c| {
            let norm = phi.column(c).norm();
            if norm > 0.0 {
                1.0 / norm
            } else {
                1.0
            }
        })
        .collect();
    let mut phi_n = phi.clone();
    for (c, s) in scale.iter().enumerate() {
        phi_n.column_mut(c).scale_mut(*s);
    }
    let svd = phi_n.clone().svd(true, true);
    let sv = &svd.singular_values;
    let (smax, smin) = (sv.max(), sv.min());
    let rank = sv.iter().filter(|s| **s > RANK_TOLERANCE * smax).count();
    if rank < n || smax.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(IdentifyError::RankDeficient { rank, unknowns: n });
    }
    let solve = |rhs: &DMatrix<f64>| {
        svd.solve(rhs, 0.0)
            .map_err(|_| IdentifyError::RankDeficient { rank, unknowns: n })
    };
    let mut theta_n = solve(&target)?;
    // Two steps of iterative refinement on the residual (Golub & Van Loan, "Matrix
    // Computations", 4th ed., section 5.3.8): they take the rounding error of the solve
    // down by about the condition number, which matters for the fast castor mode, whose
    // eigenvalue s = ln(z) / h amplifies the coefficients' error by 1 / (h |z|).
    for _ in 0..2 {
        let r = &target - &phi_n * &theta_n;
        theta_n += solve(&r)?;
    }
    // Undo the normalisation: theta (n x m) maps a regressor row to a target row.
    let mut theta = theta_n;
    for (c, s) in scale.iter().enumerate() {
        theta.row_mut(c).scale_mut(*s);
    }
    let resid = &target - &phi * &theta;
    let relative_residual = resid.norm() / target.norm().max(f64::MIN_POSITIVE);
    let companion = difference_coordinates(&companion_matrix(&theta, m, order), m, order, h);
    let z = Schur::try_new(companion, f64::EPSILON, 10_000)
        .ok_or(IdentifyError::Eigen)?
        .complex_eigenvalues();
    let mut pairs: Vec<(Complex, Complex)> = z
        .iter()
        .map(|z| (Complex::from(z.ln() / h), Complex::from(*z)))
        .collect();
    pairs = canonical_pairs(pairs);
    let eigenvalues: Vec<Complex> = pairs.iter().map(|p| p.0).collect();
    let discrete = pairs.iter().map(|p| p.1).collect();
    Ok(Identified {
        eigenvalues,
        discrete,
        relative_residual,
        condition: smax / smin,
    })
}

/// The block companion matrix of the recurrence whose coefficients are `theta` (n x m,
/// rows `i m .. (i+1) m` are `A_(i+1)` transposed): first block row `[A_1 .. A_p]`, identity
/// blocks on the sub-diagonal. Its eigenvalues are the roots of `det(z^p - sum A_i z^(p-i))`.
fn companion_matrix(theta: &DMatrix<f64>, m: usize, order: usize) -> DMatrix<f64> {
    let n = m * order;
    DMatrix::from_fn(n, n, |r, c| {
        if r < m {
            theta[(c, r)]
        } else if c + m == r {
            1.0
        } else {
            0.0
        }
    })
}

/// The companion matrix `c` (acting on delay coordinates `[y_k; y_(k-1); ...]`) in the
/// coordinates of scaled backward differences `[y_k; (y_k - y_(k-1)) / h; (y_k - 2 y_(k-1) +
/// y_(k-2)) / h^2; ...]`: the same eigenvalues, but for small `h |s|` the delay coordinates
/// are nearly collinear and the eigenvalues of `c` itself are ill-conditioned; the
/// differences are not (their eigenvectors are close to `[1, s, s^2, ...]`).
fn difference_coordinates(c: &DMatrix<f64>, m: usize, order: usize, h: f64) -> DMatrix<f64> {
    let n = m * order;
    // T maps delay to difference coordinates: block (j, i) = (-1)^i binom(j, i) / h^j.
    let binom =
        |j: usize, i: usize| (0..i).fold(1.0, |acc, k| acc * (j - k) as f64 / (k + 1) as f64);
    let block = |j: usize, i: usize| {
        if i > j {
            0.0
        } else {
            let sign = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
            sign * binom(j, i) / h.powi(j as i32)
        }
    };
    let t = DMatrix::from_fn(n, n, |r, c| {
        if r % m == c % m {
            block(r / m, c / m)
        } else {
            0.0
        }
    });
    // Its inverse: y_(k-i) = sum_j (-1)^j binom(i, j) h^j D^j, block (i, j).
    let t_inv = DMatrix::from_fn(n, n, |r, c| {
        let (i, j) = (r / m, c / m);
        if r % m != c % m || j > i {
            0.0
        } else {
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            sign * binom(i, j) * h.powi(j as i32)
        }
    });
    &t * c * &t_inv
}

/// Clean up the eigenvalues of a real matrix: imaginary parts below 1e-12 of the modulus
/// become exactly zero and the rest are sorted ([`sort_eigenvalues`]) with their discrete
/// partners kept alongside.
fn canonical_pairs(mut pairs: Vec<(Complex, Complex)>) -> Vec<(Complex, Complex)> {
    for (s, z) in pairs.iter_mut() {
        if z.im.abs() <= 1e-12 * z.abs() {
            z.im = 0.0;
            // ln of a real negative z has im = pi / h (a mode at the Nyquist frequency):
            // keep that as it is, it flags an aliased or spurious mode.
            if z.re > 0.0 {
                s.im = 0.0;
            }
        }
    }
    let mut keys: Vec<Complex> = pairs.iter().map(|p| p.0).collect();
    sort_eigenvalues(&mut keys);
    let mut out = Vec::with_capacity(pairs.len());
    for k in keys {
        if let Some(pos) = pairs.iter().position(|p| p.0 == k) {
            out.push(pairs.swap_remove(pos));
        }
    }
    out
}

/// The modes of a bicycle told apart by their structure alone (no reference values): the
/// complex pair is the weave; among the real eigenvalues the largest is the capsize and the
/// most negative the castor.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct BicycleModes {
    /// Weave eigenvalue with positive imaginary part, 1/s (`None` if no complex pair, e.g.
    /// below about 0.7 m/s for the benchmark, where the weave splits into two real roots).
    pub weave: Option<Complex>,
    /// Capsize eigenvalue (the largest real one when there is a weave pair), 1/s.
    pub capsize: Option<f64>,
    /// Castor eigenvalue (the most negative real one), 1/s.
    pub castor: Option<f64>,
}

/// Classify four eigenvalues (any order) into [`BicycleModes`]: exactly one conjugate pair
/// gives the weave, and the two real ones the capsize (larger) and castor (smaller). Any
/// other structure (two pairs, four reals) leaves the missing modes `None`; with four reals
/// the capsize and castor are still the largest and smallest.
pub fn classify(eigenvalues: &[Complex]) -> BicycleModes {
    let mut reals: Vec<f64> = eigenvalues
        .iter()
        .filter(|z| z.im == 0.0)
        .map(|z| z.re)
        .collect();
    reals.sort_by(f64::total_cmp);
    let upper: Vec<Complex> = eigenvalues.iter().filter(|z| z.im > 0.0).copied().collect();
    let weave = if upper.len() == 1 {
        Some(upper[0])
    } else {
        None
    };
    BicycleModes {
        weave,
        capsize: if reals.len() >= 2 || (weave.is_some() && !reals.is_empty()) {
            reals.last().copied()
        } else {
            None
        },
        castor: if reals.len() >= 2 {
            reals.first().copied()
        } else {
            None
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two channels that mix a damped sinusoid pair and two exponentials.
    fn synthetic(h: f64, n: usize, modes: (f64, f64, f64, f64)) -> Vec<Vec<f64>> {
        let (sigma, omega, a, b) = modes;
        (0..n)
            .map(|k| {
                let t = k as f64 * h;
                let osc = (sigma * t).exp() * (omega * t).cos();
                let osc2 = (sigma * t).exp() * (omega * t).sin();
                let e1 = (a * t).exp();
                let e2 = (b * t).exp();
                vec![
                    0.3 * osc + 0.1 * osc2 + 0.5 * e1 - 0.2 * e2,
                    -0.7 * osc + 0.4 * osc2 + 0.1 * e1 + 0.9 * e2,
                ]
            })
            .collect()
    }

    #[test]
    fn recovers_four_modes_exactly() {
        let y = synthetic(0.01, 600, (-0.775, 4.465, -0.323, -14.08));
        let id = fit_recurrence(&y, 0.01, 2).expect("fit");
        let want = [
            Complex::new(-14.08, 0.0),
            Complex::new(-0.775, -4.465),
            Complex::new(-0.775, 4.465),
            Complex::new(-0.323, 0.0),
        ];
        for (g, w) in id.eigenvalues.iter().zip(want) {
            assert!(
                (g.re - w.re).abs() < 1e-9 && (g.im - w.im).abs() < 1e-9,
                "{g:?} {w:?}"
            );
        }
        assert!(id.relative_residual < 1e-12);
        let m = classify(&id.eigenvalues);
        assert_eq!(m.castor.map(f64::round), Some(-14.0));
        assert!((m.capsize.unwrap() + 0.323).abs() < 1e-9);
        assert!((m.weave.unwrap().im - 4.465).abs() < 1e-9);
    }

    #[test]
    fn errors_name_the_problem() {
        let y = synthetic(0.01, 600, (-0.775, 4.465, -0.323, -14.08));
        assert!(matches!(
            fit_recurrence(&y, 0.0, 2),
            Err(IdentifyError::InvalidInput { .. })
        ));
        assert!(matches!(
            fit_recurrence(&y[..5], 0.01, 2),
            Err(IdentifyError::TooShort { needed: 7, .. })
        ));
        let mut bad = y.clone();
        bad[3][1] = f64::NAN;
        assert!(matches!(
            fit_recurrence(&bad, 0.01, 2),
            Err(IdentifyError::NonFinite {
                index: 3,
                channel: 1,
                ..
            })
        ));
        let zeros = vec![vec![0.0, 0.0]; 50];
        assert!(matches!(
            fit_recurrence(&zeros, 0.01, 2),
            Err(IdentifyError::RankDeficient { .. })
        ));
        let ragged = vec![vec![1.0, 2.0], vec![1.0]];
        assert!(fit_recurrence(&ragged, 0.01, 1).is_err());
        assert!(fit_recurrence(&[], 0.01, 1).is_err());
    }

    #[test]
    fn difference_coordinates_keep_the_eigenvalues() {
        // A similarity transform: the trace of every power is unchanged.
        let c = DMatrix::from_fn(6, 6, |r, k| ((r * 7 + k * 3) % 5) as f64 * 0.1 - 0.2);
        let d = difference_coordinates(&c, 2, 3, 0.01);
        for _ in 0..3 {
            assert!((c.trace() - d.trace()).abs() < 1e-9);
        }
        assert!(((&c * &c).trace() - (&d * &d).trace()).abs() < 1e-9);
        assert!(((&c * &c * &c).trace() - (&d * &d * &d).trace()).abs() < 1e-9);
    }

    #[test]
    fn classify_handles_every_structure() {
        let four_real = [-3.0, -2.0, -1.0, 0.5].map(|r| Complex::new(r, 0.0));
        let m = classify(&four_real);
        assert_eq!(
            (m.weave, m.capsize, m.castor),
            (None, Some(0.5), Some(-3.0))
        );
        let two_pairs = [
            Complex::new(-1.0, -1.0),
            Complex::new(-1.0, 1.0),
            Complex::new(-2.0, -3.0),
            Complex::new(-2.0, 3.0),
        ];
        assert_eq!(classify(&two_pairs), BicycleModes::default());
        assert_eq!(classify(&[]), BicycleModes::default());
    }
}
