//! Tests of the linearised Whipple bicycle (Meijaard et al. 2007), each against something
//! independent of the code under test: published numbers (tests/data/meijaard2007.json),
//! independently recomputed numbers (tests/data/other_models.json), a second eigenvalue
//! method, closed-form solutions and finite differences.
//!
//! Run with `--nocapture` to see the measured figures.

use bikecheck::analytic::whipple::{
    eigen::canonical, Complex, EigenReport, ModelError, WhippleModel, DEFAULT_DT,
};
use bikecheck::analytic::SteerSample;
use bikecheck::bicycle::{presets, Bicycle, PARAMETER_KEYS};
use nalgebra::{Complex as C64, Matrix4, Vector4};
use proptest::prelude::*;
use serde_json::Value;

fn load(name: &str) -> Value {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn num(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_f64().unwrap(),
        Value::String(s) => s.parse().unwrap(),
        other => panic!("not a number: {other}"),
    }
}

fn benchmark() -> WhippleModel {
    WhippleModel::from_bicycle(&presets::benchmark()).unwrap()
}

fn tms() -> WhippleModel {
    WhippleModel::from_bicycle(&presets::tms()).unwrap()
}

fn matrix(model: &WhippleModel, name: &str) -> [[f64; 2]; 2] {
    match name {
        "M" => model.m,
        "C1" => model.c1,
        "K0" => model.k0,
        "K2" => model.k2,
        _ => unreachable!(),
    }
}

/// Number of decimals of a printed number ("80.81722" -> 5, "0" -> 0).
fn decimals(printed: &str) -> i32 {
    printed.split_once('.').map_or(0, |(_, f)| f.len() as i32)
}

#[test]
fn benchmark_matrices_equal_published_values() {
    let data = load("meijaard2007.json");
    let published = &data["published"]["matrices"];
    let model = benchmark();
    let mut max_err: f64 = 0.0;
    for name in ["M", "C1", "K0", "K2"] {
        let got = matrix(&model, name);
        for i in 0..2 {
            for j in 0..2 {
                let printed = published["printed_strings"][name][i][j].as_str().unwrap();
                let want: f64 = printed.parse().unwrap();
                let err = (got[i][j] - want).abs();
                // The paper prints 14 decimals, so 1e-12 absolute. Entries printed with fewer
                // decimals are exact decimal numbers (80.81722, -80.95: sums of Table 1 values;
                // "0": structural zeros of eqs. A21, A23, A25): tolerance is their print
                // precision (half a unit of the last printed digit) or 1e-12 if larger; a
                // structural zero must come out exactly 0.
                let tol = if printed == "0" {
                    0.0
                } else {
                    (0.5 * 10f64.powi(-decimals(printed))).max(1e-12)
                };
                assert!(
                    err <= tol,
                    "{name}[{i}][{j}] = {} vs printed {printed}: error {err:e}",
                    got[i][j]
                );
                max_err = max_err.max(err);
            }
        }
    }
    eprintln!("benchmark matrices: max abs error vs published = {max_err:e}");
}

#[test]
fn benchmark_eigenvalues_equal_table_2() {
    let data = load("meijaard2007.json");
    let table = &data["published"]["table2_eigenvalues"];
    let model = benchmark();
    // v = 0: all real.
    let want0: Vec<f64> = table["v0_all_real"]
        .as_array()
        .unwrap()
        .iter()
        .map(num)
        .collect();
    let got0 = model.eigenvalues(0.0);
    let mut max_err: f64 = 0.0;
    for (g, w) in got0.iter().zip(&want0) {
        assert_eq!(g.im, 0.0);
        let err = (g.re - w).abs();
        assert!(err < 1e-12, "v = 0: {g:?} vs {w}");
        max_err = max_err.max(err);
    }
    for row in table["rows"].as_array().unwrap() {
        let v = num(&row["v_m_s"]);
        let ev = model.eigenvalues(v);
        let pair: Vec<&Complex> = ev.iter().filter(|z| z.im != 0.0).collect();
        let real: Vec<&Complex> = ev.iter().filter(|z| z.im == 0.0).collect();
        assert_eq!(pair.len(), 2, "v = {v}: {ev:?}");
        assert_eq!(
            (pair[0].re, pair[0].im),
            (pair[1].re, -pair[1].im),
            "exact conjugates"
        );
        let (castor, capsize) = (real[0].re, real[1].re); // sorted: castor most negative
                                                          // Transcription flag: the v = 7 castor entry is good to ~6e-13 only.
        let castor_tol = if v == 7.0 { 1e-11 } else { 1e-12 };
        let checks = [
            ("weave real", pair[1].re, num(&row["weave_real"]), 1e-12),
            ("weave imag", pair[1].im, num(&row["weave_imag_abs"]), 1e-12),
            ("capsize", capsize, num(&row["capsize"]), 1e-12),
            ("castor", castor, num(&row["castor"]), castor_tol),
        ];
        for (what, got, want, tol) in checks {
            let err = (got - want).abs();
            assert!(err <= tol, "v = {v} {what}: {got} vs {want}: error {err:e}");
            if !(v == 7.0 && what == "castor") {
                max_err = max_err.max(err);
            }
            if v == 7.0 && what == "castor" {
                eprintln!("table 2 v = 7 castor: error {err:e} (flagged entry, tolerance 1e-11)");
            }
        }
    }
    eprintln!("table 2 eigenvalues (44 entries + 4 at v = 0, castor v = 7 apart): max abs error = {max_err:e}");
}

#[test]
fn benchmark_eigenvalues_nalgebra_equal_table_2_too() {
    let data = load("meijaard2007.json");
    let table = &data["published"]["table2_eigenvalues"];
    let model = benchmark();
    let mut max_err: f64 = 0.0;
    for row in table["rows"].as_array().unwrap() {
        let v = num(&row["v_m_s"]);
        let ev = model.eigenvalues_nalgebra(v);
        let weave = ev.iter().find(|z| z.im > 0.0).unwrap();
        max_err = max_err.max((weave.re - num(&row["weave_real"])).abs());
        max_err = max_err.max((weave.im - num(&row["weave_imag_abs"])).abs());
    }
    eprintln!("table 2 weave entries via nalgebra: max abs error = {max_err:e}");
    assert!(max_err < 1e-11);
}

#[test]
fn benchmark_critical_speeds_equal_published() {
    let data = load("meijaard2007.json");
    let speeds = &data["published"]["table2a_speeds"]["values"];
    let model = benchmark();
    let vw = model.weave_speed().unwrap();
    let vc = model.capsize_speed().unwrap();
    let (ew, ec) = (
        (vw - num(&speeds["weave_speed"]["value"])).abs(),
        (vc - num(&speeds["capsize_speed"]["value"])).abs(),
    );
    eprintln!("weave speed {vw:.15} (error {ew:e}), capsize speed {vc:.15} (error {ec:e})");
    assert!(ew < 1e-12 && ec < 1e-12);
    // At v_w the weave pair is +-i w with the published w (printed to 14 decimals).
    let weave = model
        .eigenvalues(vw)
        .into_iter()
        .find(|z| z.im > 0.0)
        .unwrap();
    let ef = (weave.im - num(&speeds["weave_frequency_at_weave_speed_rad_s"]["value"])).abs();
    eprintln!(
        "weave frequency at v_w: error {ef:e}, real part {:e}",
        weave.re
    );
    assert!(ef < 1e-11 && weave.re.abs() < 1e-12);
    // Stable band: all real parts negative just inside it, not just outside.
    assert!(model.eigenvalues(vw + 1e-6).iter().all(|z| z.re < 0.0));
    assert!(model.eigenvalues(vc - 1e-6).iter().all(|z| z.re < 0.0));
    assert!(model.eigenvalues(vw - 1e-6).iter().any(|z| z.re > 0.0));
    assert!(model.eigenvalues(vc + 1e-6).iter().any(|z| z.re > 0.0));
}

#[test]
fn tms_matrices_equal_recomputed_values() {
    let data = load("other_models.json");
    let rec = &data["kooijman_2011_tms"]["recomputed_for_this_parameter_set"];
    let model = tms();
    let mut max_err: f64 = 0.0;
    for name in ["M", "C1", "K0", "K2"] {
        let got = matrix(&model, name);
        for i in 0..2 {
            for j in 0..2 {
                let want = num(&rec["matrices"][name][i][j]);
                let err = (got[i][j] - want).abs();
                assert!(err < 1e-14, "{name}[{i}][{j}]: {} vs {want}", got[i][j]);
                max_err = max_err.max(err);
            }
        }
    }
    eprintln!("TMS matrices: max abs error vs mpmath recomputation = {max_err:e}");
}

#[test]
fn tms_critical_speeds_and_eigenvalues() {
    let data = load("other_models.json");
    let rec = &data["kooijman_2011_tms"]["recomputed_for_this_parameter_set"];
    let model = tms();
    let vw = model.weave_speed().unwrap();
    let err = (vw - num(&rec["weave_speed_m_s"])).abs();
    eprintln!(
        "TMS weave speed {vw:.16}, error {err:e}; capsize {:?}",
        model.capsize_speed()
    );
    assert!(err < 1e-9);
    assert_eq!(model.capsize_speed(), None);
    let mut max_rel: f64 = 0.0;
    for (v, list) in rec["eigenvalues_vs_v"].as_object().unwrap() {
        let v: f64 = v.parse().unwrap();
        let mut want: Vec<Complex> = list
            .as_array()
            .unwrap()
            .iter()
            .map(|p| Complex::new(num(&p[0]), num(&p[1])))
            .collect();
        bikecheck::analytic::whipple::eigen::sort_eigenvalues(&mut want);
        let got = model.eigenvalues(v);
        for (g, w) in got.iter().zip(&want) {
            let rel = (g.re - w.re).hypot(g.im - w.im) / w.abs().max(1.0);
            max_rel = max_rel.max(rel);
        }
    }
    eprintln!("TMS eigenvalues vs recomputed (10 speeds): max relative error {max_rel:e}");
    assert!(max_rel < 1e-12);
}

/// Largest distance from each root of `a` to the nearest root of `b`, relative to
/// `1 + max |root|`.
fn set_distance(a: &[Complex; 4], b: &[Complex; 4]) -> f64 {
    let scale = 1.0 + a.iter().map(|z| z.abs()).fold(0.0, f64::max);
    let one_way = |x: &[Complex; 4], y: &[Complex; 4]| {
        x.iter()
            .map(|p| {
                y.iter()
                    .map(|q| (p.re - q.re).hypot(p.im - q.im))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    };
    one_way(a, b).max(one_way(b, a)) / scale
}

#[test]
fn fast_and_nalgebra_eigenvalues_agree_on_dense_sweeps() {
    for model in [benchmark(), tms()] {
        let speeds: Vec<f64> = (0..=10_000).map(|k| k as f64 * 0.01).collect();
        let fast = model.eigen_sweep(&speeds);
        let mut max_d: f64 = 0.0;
        let mut worst = 0.0;
        for (v, f) in speeds.iter().zip(&fast) {
            let d = set_distance(f, &model.eigenvalues_nalgebra(*v));
            if d > max_d {
                max_d = d;
                worst = *v;
            }
        }
        eprintln!(
            "{}: fast vs nalgebra over 10,001 speeds 0..100 m/s: max relative distance {max_d:e} (at v = {worst})",
            model.name
        );
        // Near the double real root at v_d the roots are only defined to ~sqrt(eps).
        assert!(max_d < 1e-7, "{max_d:e} at {worst}");
    }
}

/// Keys perturbed one by one in [`perturbed`]: geometry, gravity and masses.
const SCALAR_KEYS: [&str; 14] = [
    "w", "c", "lam", "g", "rR", "mR", "xB", "zB", "mB", "xH", "zH", "mH", "rF", "mF",
];

/// The benchmark bicycle with each of [`SCALAR_KEYS`] scaled by `1 + f[k]` and each body's
/// whole inertia tensor by `1 + f[14 + body]` (scaling a tensor keeps it realisable; the
/// benchmark's front wheel is nearly a thin disc, so entries cannot be scaled one by one).
fn perturbed(f: &[f64]) -> Bicycle {
    let mut b = presets::benchmark();
    for (key, f) in SCALAR_KEYS.iter().zip(f) {
        let x = b.get(key).unwrap();
        b.set(key, x * (1.0 + f)).unwrap();
    }
    let groups: [&[&str]; 4] = [
        &["IRxx", "IRyy"],
        &["IBxx", "IByy", "IBzz", "IBxz"],
        &["IHxx", "IHyy", "IHzz", "IHxz"],
        &["IFxx", "IFyy"],
    ];
    for (group, f) in groups.iter().zip(&f[14..]) {
        for key in *group {
            assert!(PARAMETER_KEYS.contains(key));
            let x = b.get(key).unwrap();
            b.set(key, x * (1.0 + f)).unwrap();
        }
    }
    b
}

/// Largest fast-vs-nalgebra distance seen by the proptest (f64 bits; non-negative floats
/// order like their bits).
static PROP_MAX: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn fast_eigenvalues_equal_nalgebra(
        factors in proptest::collection::vec(-0.2f64..0.2, 18),
        v in -5.0f64..30.0,
    ) {
        let b = perturbed(&factors);
        prop_assume!(b.validate().is_ok());
        let model = WhippleModel::from_bicycle(&b).unwrap();
        let fast = model.eigenvalues(v);
        let slow = model.eigenvalues_nalgebra(v);
        // Distance allowed: 1e-9, or the conditioning of a near-double root (sqrt(eps) times
        // the separation scale) when two roots are close.
        let min_sep = (0..4).flat_map(|i| (i + 1..4).map(move |j| (i, j)))
            .map(|(i, j)| (slow[i].re - slow[j].re).hypot(slow[i].im - slow[j].im))
            .fold(f64::INFINITY, f64::min);
        let scale = 1.0 + slow.iter().map(|z| z.abs()).fold(0.0, f64::max);
        let tol = if min_sep > 1e-3 * scale { 1e-9 } else { 1e-6 };
        let d = set_distance(&fast, &slow);
        if tol == 1e-9 {
            // Report the running maximum (well-separated roots), printed when it grows.
            let prev = PROP_MAX.fetch_max(d.to_bits(), std::sync::atomic::Ordering::Relaxed);
            if d.to_bits() > prev {
                eprintln!("proptest fast vs nalgebra: running max relative distance {d:e}");
            }
        }
        prop_assert!(d < tol, "v = {v}: fast {fast:?} nalgebra {slow:?}: {d:e}");
        // Both are canonical: sorted, exact conjugate pairs.
        prop_assert_eq!(canonical(fast), fast);
    }
}

/// Eigenvector of the state matrix for eigenvalue `s`: `[q, s q]` with `q` in the null space
/// of `P(s) = M s^2 + v C1 s + K(v)` (from the row of P with the larger entries).
fn state_eigenvector(model: &WhippleModel, v: f64, s: C64<f64>) -> Vector4<C64<f64>> {
    let k = model.stiffness(v);
    let p = |i: usize, j: usize| s * s * model.m[i][j] + s * (v * model.c1[i][j]) + k[i][j];
    let (r0, r1) = ((p(0, 0), p(0, 1)), (p(1, 0), p(1, 1)));
    let (a, b) = if r0.0.norm() + r0.1.norm() >= r1.0.norm() + r1.1.norm() {
        r0
    } else {
        r1
    };
    let q = [-b, a];
    Vector4::new(q[0], q[1], s * q[0], s * q[1])
}

/// Closed-form free response `x(t) = V exp(Lambda t) V^-1 x0` from the eigen-decomposition.
fn modal(model: &WhippleModel, v: f64, x0: [f64; 4], t: f64) -> [f64; 4] {
    let ev = model.eigenvalues_nalgebra(v);
    let cols: Vec<Vector4<C64<f64>>> = ev
        .iter()
        .map(|z| state_eigenvector(model, v, C64::new(z.re, z.im)))
        .collect();
    let vm = Matrix4::from_columns(&cols);
    let vinv = vm.try_inverse().unwrap();
    let x0c = Vector4::new(x0[0], x0[1], x0[2], x0[3]).map(|x| C64::new(x, 0.0));
    let c = vinv * x0c;
    let mut x = Vector4::zeros();
    for (i, z) in ev.iter().enumerate() {
        let e = (C64::new(z.re, z.im) * t).exp();
        x += cols[i] * (c[i] * e);
    }
    [x[0].re, x[1].re, x[2].re, x[3].re]
}

#[test]
fn free_response_equals_modal_closed_form() {
    let cases = [
        (benchmark(), 5.0, [0.05, 0.0, 0.0, 0.0]),
        (benchmark(), 3.0, [0.0, 0.02, 0.1, 0.0]),
        (benchmark(), 8.0, [0.01, -0.01, 0.0, 0.3]),
        (tms(), 2.0, [0.05, 0.0, 0.0, 0.0]),
    ];
    for (model, v, x0) in cases {
        let n = 5001; // 5 s
        let r = model.free_response(v, x0, DEFAULT_DT, n).unwrap();
        assert_eq!(r.len(), n);
        let mut max_err: f64 = 0.0;
        let mut max_x: f64 = 0.0;
        for k in 0..n {
            let want = modal(&model, v, x0, r.time[k]);
            let got = [r.roll[k], r.steer[k], r.roll_rate[k], r.steer_rate[k]];
            for i in 0..4 {
                max_err = max_err.max((got[i] - want[i]).abs());
                max_x = max_x.max(want[i].abs());
            }
        }
        let rel = max_err / max_x;
        eprintln!(
            "free response {} v = {v}: max error / max |x| = {rel:e} over 5 s at dt = 1e-3",
            model.name
        );
        assert!(rel <= 1e-9);
        assert!(r.steer_torque.iter().all(|t| *t == 0.0));
    }
}

#[test]
fn prescribed_zero_steer_gives_cosh_roll() {
    for model in [benchmark(), tms()] {
        let v = 4.0;
        // The roll row with delta = 0 is M00 phi'' + g K0_00 phi = 0 (C1_00 = K2_00 = 0).
        assert_eq!(model.c1[0][0], 0.0);
        assert_eq!(model.k2[0][0], 0.0);
        let omega = (-model.gravity * model.k0[0][0] / model.m[0][0]).sqrt();
        let (phi0, rate0) = (0.01, -0.02);
        let zero = |_t: f64| SteerSample::default();
        let n = 2001;
        let r = model
            .prescribed_steer_response(v, [phi0, rate0], &zero, DEFAULT_DT, n)
            .unwrap();
        let mut max_rel: f64 = 0.0;
        for k in 0..n {
            let t = r.time[k];
            let want = phi0 * (omega * t).cosh() + rate0 / omega * (omega * t).sinh();
            let want_rate = phi0 * omega * (omega * t).sinh() + rate0 * (omega * t).cosh();
            max_rel = max_rel.max((r.roll[k] - want).abs() / want.abs().max(phi0));
            max_rel = max_rel.max((r.roll_rate[k] - want_rate).abs() / want_rate.abs().max(phi0));
            assert_eq!(r.yaw[k], 0.0);
            assert!((r.x[k] - v * t).abs() < 1e-9);
        }
        eprintln!(
            "{}: zero steer vs cosh closed form over 2 s: max relative error {max_rel:e}",
            model.name
        );
        assert!(max_rel < 1e-9);
    }
}

#[test]
fn prescribed_steer_torque_satisfies_steer_row_by_finite_differences() {
    let model = benchmark();
    let v = 5.0;
    let (amp, w) = (0.02, 3.0);
    let signal = move |t: f64| SteerSample {
        angle: amp * (w * t).sin(),
        rate: amp * w * (w * t).cos(),
        accel: -amp * w * w * (w * t).sin(),
    };
    let dt = DEFAULT_DT;
    let r = model
        .prescribed_steer_response(v, [0.0, 0.0], &signal, dt, 3001)
        .unwrap();
    let k = model.stiffness(v);
    let (m, c) = (model.m, model.c1);
    let (mut max_steer, mut max_roll, mut max_t): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for i in 1..r.len() - 1 {
        // Independent finite differences of the returned angle series.
        let d1 = |s: &[f64]| (s[i + 1] - s[i - 1]) / (2.0 * dt);
        let d2 = |s: &[f64]| (s[i + 1] - 2.0 * s[i] + s[i - 1]) / (dt * dt);
        let (phi, delta) = (r.roll[i], r.steer[i]);
        let (phid, deltad) = (d1(&r.roll), d1(&r.steer));
        let (phidd, deltadd) = (d2(&r.roll), d2(&r.steer));
        let row = |j: usize| {
            m[j][0] * phidd
                + m[j][1] * deltadd
                + v * (c[j][0] * phid + c[j][1] * deltad)
                + k[j][0] * phi
                + k[j][1] * delta
        };
        max_steer = max_steer.max((row(1) - r.steer_torque[i]).abs());
        max_roll = max_roll.max(row(0).abs());
        max_t = max_t.max(r.steer_torque[i].abs());
    }
    eprintln!(
        "prescribed steer: |steer row (FD) - T_delta| max {max_steer:e} N m (max |T_delta| {max_t:.4} N m); roll row residual {max_roll:e} N m"
    );
    assert!(max_steer < 1e-5 * max_t);
    assert!(max_roll < 1e-4 * max_t);
    // Heading: closed-form integral of psi' = (v delta + c delta') cos(lambda) / w.
    let cl = model.steer_axis_tilt.cos() / model.wheelbase;
    let mut max_yaw: f64 = 0.0;
    for (t, yaw) in r.time.iter().zip(&r.yaw) {
        let want = cl * (v * amp * (1.0 - (w * t).cos()) / w + model.trail * amp * (w * t).sin());
        max_yaw = max_yaw.max((yaw - want).abs());
    }
    eprintln!("prescribed steer: heading vs closed-form integral: max error {max_yaw:e} rad");
    assert!(max_yaw < 1e-12);
}

#[test]
fn signs_steer_right_turns_right_and_locked_steer_falls_further() {
    let model = benchmark();
    let v = 5.0;
    // Constant steer to the right: heading turns right (yaw > 0), path goes right (world y < 0).
    let right = |_t: f64| SteerSample {
        angle: 0.01,
        rate: 0.0,
        accel: 0.0,
    };
    let r = model
        .prescribed_steer_response(v, [0.0, 0.0], &right, DEFAULT_DT, 1001)
        .unwrap();
    let last = r.len() - 1;
    assert!(r.yaw_rate[0] > 0.0 && r.yaw[last] > 0.0 && r.y[last] < 0.0);
    let expected_rate = v * 0.01 * model.steer_axis_tilt.cos() / model.wheelbase;
    assert!((r.yaw[last] - expected_rate * 1.0).abs() < 1e-12);
    // Steering right makes the bicycle lean left (the centrifugal roll torque): roll < 0.
    assert!(r.roll[last] < 0.0);
    // Lean right with the steer locked straight: falls further right.
    let locked = |_t: f64| SteerSample::default();
    let r = model
        .prescribed_steer_response(v, [0.01, 0.0], &locked, DEFAULT_DT, 1001)
        .unwrap();
    assert!(r.roll[last] > 0.05 && r.roll.windows(2).all(|w| w[1] >= w[0]));
    // Free bicycle leaning right in the stable band steers right (into the lean).
    let r = model
        .free_response(v, [0.01, 0.0, 0.0, 0.0], DEFAULT_DT, 200)
        .unwrap();
    assert!(r.steer[199] > 0.0);
}

#[test]
fn eigen_report_json_shape_and_table() {
    let speeds = [0.0, 2.5, 5.0];
    let report = EigenReport::new(&presets::benchmark(), &speeds).unwrap();
    let json: Value = serde_json::to_value(&report).unwrap();
    let obj = json.as_object().unwrap();
    let mut keys: Vec<&str> = obj.keys().map(|s| s.as_str()).collect();
    keys.sort();
    assert_eq!(keys, ["bicycle", "capsize_speed", "speeds", "weave_speed"]);
    assert_eq!(json["bicycle"], "benchmark");
    assert!(json["weave_speed"].is_f64() && json["capsize_speed"].is_f64());
    let rows = json["speeds"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for (row, v) in rows.iter().zip(speeds) {
        let mut k: Vec<&str> = row
            .as_object()
            .unwrap()
            .keys()
            .map(|s| s.as_str())
            .collect();
        k.sort();
        assert_eq!(k, ["eigenvalues", "speed"]);
        assert_eq!(row["speed"].as_f64().unwrap(), v);
        let ev = row["eigenvalues"].as_array().unwrap();
        assert_eq!(ev.len(), 4);
        for z in ev {
            let mut k: Vec<&str> = z.as_object().unwrap().keys().map(|s| s.as_str()).collect();
            k.sort();
            assert_eq!(k, ["im", "re"]);
        }
    }
    let back: EigenReport = serde_json::from_value(json).unwrap();
    assert_eq!(back, report);
    let table = report.to_table();
    eprintln!("{table}");
    assert!(table.contains("4.292382536341") && table.contains("6.024262015388"));
    assert_eq!(table.lines().count(), 5 + speeds.len());
    // TMS: no capsize speed -> null.
    let tms = EigenReport::new(&presets::tms(), &speeds).unwrap();
    let json = serde_json::to_value(&tms).unwrap();
    assert!(json["capsize_speed"].is_null());
    assert!(tms.to_table().contains("none"));
}

#[test]
fn errors_not_panics() {
    let mut b = presets::benchmark();
    b.rear_wheel.radius = 0.0;
    match WhippleModel::from_bicycle(&b) {
        Err(e @ ModelError::ZeroRadiusWithSpin { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("rR") && msg.contains("IRyy"), "{msg}");
        }
        other => panic!("{other:?}"),
    }
    let mut b = presets::benchmark();
    b.rear_body.mass = f64::NAN;
    assert!(matches!(
        WhippleModel::from_bicycle(&b),
        Err(ModelError::Parameter(_))
    ));
    assert!(EigenReport::new(&presets::benchmark(), &[1.0, f64::NAN]).is_err());
    let model = benchmark();
    assert!(model.free_response(1.0, [0.0; 4], 0.0, 10).is_err());
    assert!(model
        .free_response(f64::INFINITY, [0.0; 4], 1e-3, 10)
        .is_err());
    assert!(model
        .free_response(1.0, [f64::NAN, 0.0, 0.0, 0.0], 1e-3, 10)
        .is_err());
    assert!(model
        .free_response(1.0, [0.0; 4], 1e-3, 0)
        .unwrap()
        .is_empty());
    for v in [f64::NAN, f64::INFINITY, -1e300, 1e300] {
        let _ = model.eigenvalues(v);
        let _ = model.eigenvalues_nalgebra(v);
    }
    // Unstable response grows until it is no longer finite: stops early, no panic.
    let r = model
        .free_response(0.0, [0.1, 0.0, 0.0, 0.0], 1.0, 10_000)
        .unwrap();
    assert!(r.len() < 10_000);
}

#[test]
fn root_locus_png_is_written() {
    use bikecheck::plot::{root_locus, EigenMarker, MarkerSet};
    let dir = tempfile::tempdir().unwrap();
    let speeds: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.01).collect();
    let report = EigenReport::new(&presets::benchmark(), &speeds).unwrap();
    let markers = MarkerSet {
        label: "engine (identified)".into(),
        points: [2.0, 4.0, 6.0, 8.0]
            .iter()
            .flat_map(|&v| {
                report.speeds[(v * 100.0) as usize]
                    .eigenvalues
                    .iter()
                    .map(move |&z| EigenMarker {
                        speed: v,
                        eigenvalue: Complex::new(z.re + 0.2, z.im),
                    })
            })
            .collect(),
    };
    let path = dir.path().join("root_locus.png");
    root_locus(&report, &path, Some(&[markers])).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert!(bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"));
    if let Ok(keep) = std::env::var("BIKECHECK_KEEP_PNG") {
        std::fs::copy(&path, keep).unwrap();
    }
    let tms_report = EigenReport::new(&presets::tms(), &speeds).unwrap();
    root_locus(&tms_report, &dir.path().join("tms.png"), None).unwrap();
    if let Ok(keep) = std::env::var("BIKECHECK_KEEP_PNG") {
        std::fs::copy(dir.path().join("tms.png"), format!("{keep}.tms.png")).unwrap();
    }
    let empty = EigenReport {
        speeds: vec![],
        ..report
    };
    assert!(root_locus(&empty, &dir.path().join("empty.png"), None).is_err());
}

#[test]
fn benchmark_bifurcation_double_root_equals_table_2a() {
    // v_d: two positive real roots merge into the weave pair, a double root s_d of the
    // characteristic polynomial: p(s_d; v_d) = dp/ds(s_d; v_d) = 0. Solved by Newton in
    // (s, v) on the closed-form coefficients (Jacobian in v by central differences), from a
    // start read off the root locus.
    let data = load("meijaard2007.json");
    let speeds = &data["published"]["table2a_speeds"]["values"];
    let model = benchmark();
    let p = |s: f64, v: f64| {
        let a = model.char_poly(v).a;
        let f = (((a[4] * s + a[3]) * s + a[2]) * s + a[1]) * s + a[0];
        let df = ((4.0 * a[4] * s + 3.0 * a[3]) * s + 2.0 * a[2]) * s + a[1];
        let ddf = (12.0 * a[4] * s + 6.0 * a[3]) * s + 2.0 * a[2];
        (f, df, ddf)
    };
    let (mut s, mut v) = (3.8, 0.7);
    for _ in 0..50 {
        let (f, df, ddf) = p(s, v);
        let h = 1e-6;
        let (fp, dfp, _) = p(s, v + h);
        let (fm, dfm, _) = p(s, v - h);
        let (f_v, df_v) = ((fp - fm) / (2.0 * h), (dfp - dfm) / (2.0 * h));
        // [[df, f_v], [ddf, df_v]] [ds, dv] = -[f, df]
        let det = df * df_v - f_v * ddf;
        let ds = -(f * df_v - f_v * df) / det;
        let dv = -(df * df - f * ddf) / det;
        s += ds;
        v += dv;
        if ds.abs() < 1e-16 && dv.abs() < 1e-16 {
            break;
        }
    }
    let ev = num(&speeds["bifurcation_speed"]["value"]);
    let es = num(&speeds["double_root_at_bifurcation"]["value"]);
    eprintln!(
        "bifurcation: v_d = {v:.15} (error {:e}), double root {s:.15} (error {:e})",
        (v - ev).abs(),
        (s - es).abs()
    );
    assert!((v - ev).abs() < 1e-12 && (s - es).abs() < 1e-12);
}

#[test]
fn a_prescribed_steer_step_gives_the_roll_rate_its_jump() {
    // Momentum form of the roll row: M00 phi' + M01 delta' + v C1_01 delta is continuous
    // through a step of delta, so phi' jumps by -v C1_01 d_delta / M00.
    let w = WhippleModel::from_bicycle(&presets::benchmark()).unwrap();
    let (v, step, t0, dt) = (5.0, 0.01, 0.1, 1e-3);
    let signal = move |t: f64| SteerSample {
        angle: if t >= t0 - 1e-12 { step } else { 0.0 },
        rate: 0.0,
        accel: 0.0,
    };
    let r = w
        .prescribed_steer_response(v, [0.0, 0.0], &signal, dt, 201)
        .unwrap();
    let k = (t0 / dt).round() as usize;
    let jump = r.roll_rate[k] - r.roll_rate[k - 1];
    let want = -v * w.c1[0][1] * step / w.m[0][0];
    assert!(
        (jump - want).abs() < 0.02 * want.abs(),
        "jump {jump} want {want}"
    );
    // Steering right (positive) throws the bicycle to the left.
    assert!(jump < 0.0);
}
