//! The one stepping routine every analytic model uses: classical fixed-step fourth-order
//! Runge-Kutta (RK4).
//!
//! Why RK4 and not an adaptive crate: every model is sampled on the scene's fixed time grid
//! (the engine's grid), the systems are small (2 to 5 states) and smooth, and a fixed step
//! makes runs bit-for-bit repeatable whatever the platform's thread count. With the default
//! step of 1 ms and the models' fastest time constants (about 0.02 s for the benchmark's
//! castor mode at 10 m/s) the local error, O((lambda dt)^5), is far below 1e-9 relative; tests
//! check it against closed forms.

/// One RK4 step of `x' = f(t, x)` from `(t, x)` over `dt`.
pub fn rk4_step<const N: usize, F>(f: &F, t: f64, x: &[f64; N], dt: f64) -> [f64; N]
where
    F: Fn(f64, &[f64; N]) -> [f64; N],
{
    let add = |a: &[f64; N], b: &[f64; N], s: f64| -> [f64; N] {
        let mut out = *a;
        for i in 0..N {
            out[i] += s * b[i];
        }
        out
    };
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * dt, &add(x, &k1, 0.5 * dt));
    let k3 = f(t + 0.5 * dt, &add(x, &k2, 0.5 * dt));
    let k4 = f(t + dt, &add(x, &k3, dt));
    let mut out = *x;
    for i in 0..N {
        out[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

/// Integrate `x' = f(t, x)` from `x0` at `t = 0` and return the state at each of the `n`
/// sample times `k * dt` (`k = 0..n`), the first being `x0`. Stops early (shorter output) if
/// the state stops being finite.
pub fn integrate<const N: usize, F>(f: F, x0: [f64; N], dt: f64, n: usize) -> Vec<[f64; N]>
where
    F: Fn(f64, &[f64; N]) -> [f64; N],
{
    let mut out = Vec::with_capacity(n);
    let mut x = x0;
    for k in 0..n {
        if !x.iter().all(|v| v.is_finite()) {
            break;
        }
        out.push(x);
        if k + 1 < n {
            x = rk4_step(&f, k as f64 * dt, &x, dt);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_oscillator_matches_closed_form_to_1e9() {
        // x'' = -w^2 x, x(0) = 1, x'(0) = 0: x = cos(w t). Over 10 s at 1 ms.
        let w = 3.0;
        let xs = integrate(
            |_, s: &[f64; 2]| [s[1], -w * w * s[0]],
            [1.0, 0.0],
            1e-3,
            10_001,
        );
        let t = 10.0;
        let err = (xs[10_000][0] - (w * t).cos()).abs();
        assert!(err < 1e-9, "error {err}");
    }

    #[test]
    fn fourth_order_convergence() {
        let run = |dt: f64| {
            let n = (1.0 / dt).round() as usize + 1;
            let xs = integrate(|_, s: &[f64; 1]| [s[0]], [1.0], dt, n);
            (xs[n - 1][0] - 1f64.exp()).abs()
        };
        let ratio = run(0.02) / run(0.01);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }
}
