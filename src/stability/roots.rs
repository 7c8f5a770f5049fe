//! Root finding on an expensive scalar function of one variable (here: an identified growth
//! rate against the engine's initial speed, each evaluation a fresh engine run).
//!
//! The method is the Illinois variant of regula falsi (Dowell & Jarratt 1971, "A modified
//! regula falsi method for computing the root of an equation", BIT 11:168-174): it keeps a
//! sign-changing bracket, so it cannot diverge, and halving the function value kept at a
//! stagnant end restores superlinear convergence (order about 1.44 per evaluation).

/// Result of [`illinois`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Root {
    /// The root estimate: the last evaluated point (or the exact zero found).
    pub x: f64,
    /// The function value there.
    pub fx: f64,
    /// Final bracket `[lo, hi]` (the function changes sign across it).
    pub bracket: (f64, f64),
    /// Function evaluations spent inside [`illinois`] (the bracket ends' values are given).
    pub evaluations: usize,
    /// Whether the tolerance was met before running out of evaluations.
    pub converged: bool,
}

/// Why a root could not be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RootError<E> {
    /// The bracket ends do not have function values of opposite signs (or are not finite).
    #[error(
        "no sign change to bracket a root: f({lo}) = {f_lo}, f({hi}) = {f_hi} (both must be \
         finite, of opposite signs)"
    )]
    NoBracket {
        /// Lower end.
        lo: f64,
        /// Its value.
        f_lo: f64,
        /// Upper end.
        hi: f64,
        /// Its value.
        f_hi: f64,
    },
    /// An evaluation of the function failed.
    #[error("evaluation at {x} failed: {error}")]
    Evaluation {
        /// Where.
        x: f64,
        /// The function's error.
        error: E,
    },
}

/// Find a root of `f` in `[lo, hi]` given `f_lo = f(lo)` and `f_hi = f(hi)` of opposite signs,
/// by the Illinois method, until two successive estimates differ by less than `tol` or the
/// bracket is narrower than `tol` (same unit as x), with at most `max_evals` evaluations.
/// A non-finite evaluation is an error, as is any error of `f`.
pub fn illinois<E>(
    mut f: impl FnMut(f64) -> Result<f64, E>,
    lo: f64,
    hi: f64,
    f_lo: f64,
    f_hi: f64,
    tol: f64,
    max_evals: usize,
) -> Result<Root, RootError<E>> {
    let no_bracket = RootError::NoBracket { lo, f_lo, hi, f_hi };
    if !(lo.is_finite() && hi.is_finite() && f_lo.is_finite() && f_hi.is_finite()) {
        return Err(no_bracket);
    }
    let done = |x: f64, fx: f64, a: f64, b: f64, evaluations| Root {
        x,
        fx,
        bracket: (a.min(b), a.max(b)),
        evaluations,
        converged: true,
    };
    if f_lo == 0.0 {
        return Ok(done(lo, 0.0, lo, lo, 0));
    }
    if f_hi == 0.0 {
        return Ok(done(hi, 0.0, hi, hi, 0));
    }
    if f_lo.signum() == f_hi.signum() {
        return Err(no_bracket);
    }
    // (a, fa) and (b, fb) bracket the root; b is the newest point.
    let (mut a, mut fa, mut b, mut fb) = (lo, f_lo, hi, f_hi);
    let mut last_x = f64::NAN;
    // Which end was kept by the previous step (to apply the Illinois halving).
    let mut kept_a_before = false;
    for k in 1..=max_evals {
        let x = b - fb * (b - a) / (fb - fa);
        // Stay strictly inside the bracket (rounding near convergence).
        let x = if x > a.min(b) && x < a.max(b) {
            x
        } else {
            0.5 * (a + b)
        };
        let fx = f(x).map_err(|error| RootError::Evaluation { x, error })?;
        if !fx.is_finite() {
            return Err(RootError::NoBracket {
                lo: x,
                f_lo: fx,
                hi: b,
                f_hi: fb,
            });
        }
        if fx == 0.0 {
            return Ok(done(x, fx, x, x, k));
        }
        if fx.signum() == fb.signum() {
            // The root is between a and x: a is kept again.
            if kept_a_before {
                fa *= 0.5;
            }
            kept_a_before = true;
        } else {
            // The root is between b and x: b becomes the kept end.
            a = b;
            fa = fb;
            kept_a_before = false;
        }
        b = x;
        fb = fx;
        if (x - last_x).abs() < tol || (a - b).abs() < tol {
            return Ok(done(x, fx, a, b, k));
        }
        last_x = x;
    }
    Ok(Root {
        x: b,
        fx: fb,
        bracket: (a.min(b), a.max(b)),
        evaluations: max_evals,
        converged: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(f: impl Fn(f64) -> f64) -> impl FnMut(f64) -> Result<f64, ()> {
        move |x| Ok(f(x))
    }

    #[test]
    fn finds_roots_of_smooth_functions_in_few_evaluations() {
        let f = |x: f64| x * x - 2.0;
        let r = illinois(ok(f), 1.0, 2.0, f(1.0), f(2.0), 1e-10, 30).unwrap();
        assert!((r.x - 2f64.sqrt()).abs() < 1e-10, "{r:?}");
        assert!(r.converged && r.evaluations < 12, "{r:?}");
        // Decreasing function, like the weave growth rate against speed.
        let g = |v: f64| (4.2924 - v) * (1.0 + 0.3 * v);
        let r = illinois(ok(g), 4.0, 4.5, g(4.0), g(4.5), 1e-9, 30).unwrap();
        assert!((r.x - 4.2924).abs() < 1e-9 && r.evaluations < 10, "{r:?}");
    }

    #[test]
    fn refuses_a_non_bracket_and_reports_failures() {
        let f = |x: f64| x * x + 1.0;
        assert!(matches!(
            illinois(ok(f), -1.0, 1.0, 2.0, 2.0, 1e-9, 10),
            Err(RootError::NoBracket { .. })
        ));
        assert!(matches!(
            illinois(ok(f), -1.0, 1.0, f64::NAN, 2.0, 1e-9, 10),
            Err(RootError::NoBracket { .. })
        ));
        let r = illinois(|_x| Err::<f64, _>("boom"), 0.0, 1.0, -1.0, 1.0, 1e-9, 10);
        assert!(matches!(
            r,
            Err(RootError::Evaluation { error: "boom", .. })
        ));
        let r = illinois(ok(|x| x - 0.3), 0.0, 1.0, -0.3, 0.7, 1e-12, 1).unwrap();
        assert!(!r.converged && r.evaluations == 1);
        let r = illinois(ok(|x| x), 0.0, 1.0, 0.0, 1.0, 1e-12, 5).unwrap();
        assert_eq!(r.x, 0.0);
    }
}
