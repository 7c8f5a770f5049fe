//! Richardson extrapolation to a zero step (Richardson 1911, "The approximate arithmetical
//! solution by finite differences of physical problems", Phil. Trans. R. Soc. A 210) with
//! the observed order of convergence estimated from three step sizes (Roache 1998,
//! "Verification and Validation in Computational Science and Engineering", section 5.4).
//!
//! Model: `f(h) = f0 + C h^p`. Three values at `h1 > h2 > h3` determine `f0`, `C` and `p`.

/// Result of [`extrapolate`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Extrapolation {
    /// The extrapolated value `f0 = f(0)`.
    pub value: f64,
    /// Observed order of convergence p (`None` when it could not be determined and
    /// `assumed_order` was used).
    pub order: Option<f64>,
    /// The order used for the extrapolation.
    pub order_used: f64,
}

/// Range of orders searched by [`observed_order`].
pub const ORDER_RANGE: (f64, f64) = (0.05, 12.0);

/// The order p such that `(f1 - f2) / (f2 - f3) = (h1^p - h2^p) / (h2^p - h3^p)` for
/// `h1 > h2 > h3 > 0`, found by bisection on [`ORDER_RANGE`]. `None` when the differences
/// do not decrease monotonically with h (no asymptotic range), a difference is zero, or the
/// steps are not strictly decreasing and positive.
pub fn observed_order(h: [f64; 3], f: [f64; 3]) -> Option<f64> {
    let [h1, h2, h3] = h;
    if !(h1 > h2 && h2 > h3 && h3 > 0.0 && f.iter().all(|x| x.is_finite())) {
        return None;
    }
    let (d12, d23) = (f[0] - f[1], f[1] - f[2]);
    if d12 == 0.0 || d23 == 0.0 || d12.signum() != d23.signum() {
        return None;
    }
    let ratio = d12 / d23;
    // g(p) = (h1^p - h2^p) / (h2^p - h3^p) increases with p (for equal step ratios r it is
    // r^p); solve g(p) = ratio.
    let g = |p: f64| (h1.powf(p) - h2.powf(p)) / (h2.powf(p) - h3.powf(p));
    let (mut lo, mut hi) = ORDER_RANGE;
    if !(g(lo) <= ratio && ratio <= g(hi)) {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) < ratio {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The finite values at distinct positive steps, coarsest first.
fn points(h: &[f64], f: &[f64]) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = h
        .iter()
        .zip(f)
        .filter(|(h, f)| h.is_finite() && **h > 0.0 && f.is_finite())
        .map(|(h, f)| (*h, *f))
        .collect();
    pts.sort_by(|a, b| b.0.total_cmp(&a.0));
    pts.dedup_by(|a, b| a.0 == b.0);
    pts
}

/// The observed order of the three finest of `pts` (coarsest first), if there are three.
fn finest_order(pts: &[(f64, f64)]) -> Option<f64> {
    let fine = &pts[pts.len().saturating_sub(3)..];
    (fine.len() == 3)
        .then(|| {
            observed_order(
                [fine[0].0, fine[1].0, fine[2].0],
                [fine[0].1, fine[1].1, fine[2].1],
            )
        })
        .flatten()
}

/// `f0` of `f = f0 + C h^p` through the two finest of `pts` (at least two, coarsest first).
fn limit_of_two_finest(pts: &[(f64, f64)], p: f64) -> f64 {
    let (h2, f2) = pts[pts.len() - 2];
    let (h3, f3) = pts[pts.len() - 1];
    let r = (h2 / h3).powf(p);
    f3 + (f3 - f2) / (r - 1.0)
}

/// Extrapolate the values `f` at steps `h` (any order, at least two) to h = 0. With three
/// or more, the three finest give the observed order ([`observed_order`]); if it cannot be
/// determined (or fewer than three steps are given), `assumed_order` is used with the two
/// finest steps. `None` for fewer than two finite values at distinct positive steps.
pub fn extrapolate(h: &[f64], f: &[f64], assumed_order: f64) -> Option<Extrapolation> {
    let pts = points(h, f);
    if pts.len() < 2 {
        return None;
    }
    let order = finest_order(&pts);
    let p = order.unwrap_or(assumed_order);
    let value = limit_of_two_finest(&pts, p);
    value.is_finite().then_some(Extrapolation {
        value,
        order,
        order_used: p,
    })
}

/// First-order Richardson extrapolation from the two finest steps, `f0 = f3 + (f3 - f2) /
/// (h2 / h3 - 1)`, with the observed order of the three finest (when there are three) kept
/// as a check on the assumption. For a quantity known to converge at first order (rapier's
/// integrator is first order in its step) this is more robust than extrapolating with the
/// observed order: that order comes from the coarsest step too, where the error is furthest
/// from its asymptotic form, and a small error in it moves the extrapolated value a lot.
/// `None` for fewer than two finite values at distinct positive steps.
pub fn extrapolate_first_order(h: &[f64], f: &[f64]) -> Option<Extrapolation> {
    let pts = points(h, f);
    if pts.len() < 2 {
        return None;
    }
    let value = limit_of_two_finest(&pts, 1.0);
    value.is_finite().then_some(Extrapolation {
        value,
        order: finest_order(&pts),
        order_used: 1.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_order_and_limit_of_a_power_law() {
        for p in [1.0, 2.0, 1.5] {
            let h = [2e-3, 1e-3, 0.5e-3];
            let f = h.map(|h: f64| 6.0243 - 3.0 * h.powf(p));
            let x = extrapolate(&h, &f, 1.0).unwrap();
            assert!((x.order.unwrap() - p).abs() < 1e-9, "{x:?}");
            assert!((x.value - 6.0243).abs() < 1e-12, "{x:?}");
        }
        // Unequal ratios.
        let h = [3e-3, 1e-3, 0.25e-3];
        let f = h.map(|h: f64| 1.0 + 5.0 * h * h);
        let x = extrapolate(&h, &f, 1.0).unwrap();
        assert!((x.order.unwrap() - 2.0).abs() < 1e-9 && (x.value - 1.0).abs() < 1e-12);
    }

    #[test]
    fn falls_back_to_the_assumed_order() {
        // Oscillating differences: no observed order.
        let x = extrapolate(&[2e-3, 1e-3, 0.5e-3], &[1.0, 1.1, 1.05], 1.0).unwrap();
        assert_eq!(x.order, None);
        assert!((x.value - 1.0).abs() < 1e-12);
        let x = extrapolate(&[1e-3, 0.5e-3], &[2.0, 1.5], 1.0).unwrap();
        assert!((x.value - 1.0).abs() < 1e-12);
        assert!(extrapolate(&[1e-3], &[1.0], 1.0).is_none());
        assert!(extrapolate(&[1e-3, 1e-3], &[1.0, 2.0], 1.0).is_none());
        assert_eq!(observed_order([1.0, 1.0, 0.5], [1.0, 2.0, 3.0]), None);
    }

    #[test]
    fn first_order_uses_the_two_finest_and_reports_the_observed_order() {
        // f = 2 + 3 h + 40 h^2: the first-order extrapolation from the two finest leaves the
        // second-order term of the finest step, -40 h2 h3 (h2 h3 = 2 * 0.25^2 ms^2 here).
        let h = [1e-3, 0.5e-3, 0.25e-3];
        let f = h.map(|h: f64| 2.0 + 3.0 * h + 40.0 * h * h);
        let x = extrapolate_first_order(&h, &f).unwrap();
        assert!(
            (x.value - (2.0 - 40.0 * 0.5e-3 * 0.25e-3)).abs() < 1e-12,
            "{x:?}"
        );
        assert_eq!(x.order_used, 1.0);
        let p = x.order.unwrap();
        assert!(p > 1.0 && p < 1.1, "{p}");
        // Pure first order: exact.
        let f = h.map(|h: f64| 6.0243 - 2.0 * h);
        assert!((extrapolate_first_order(&h, &f).unwrap().value - 6.0243).abs() < 1e-12);
        assert!(extrapolate_first_order(&[1e-3], &[1.0]).is_none());
    }
}
