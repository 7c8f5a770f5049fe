//! Tests of the nonlinear Whipple bicycle, each against something independent of the code:
//! the published Basu-Mandal et al. (2007) Table 1, the published linear benchmark
//! (Meijaard et al. 2007: M, C1, K0, K2, Table 2 eigenvalues and critical speeds), the linear
//! model's own implementation, conservation of energy, mirror symmetry and the closed-form
//! pendulum about the contact line.
//!
//! Run with `--nocapture` to see the measured figures.

use bikecheck::analytic::whipple::WhippleModel;
use bikecheck::analytic::whipple_nonlinear::kinematics::{
    FRONT_WHEEL, PITCH, REAR_WHEEL, ROLL, STEER, X, Y, YAW, Z,
};
use bikecheck::analytic::whipple_nonlinear::simulate::{self, Initial};
use bikecheck::analytic::whipple_nonlinear::{
    Axis, Configuration, Drive, Inputs, NonlinearWhipple, RearDrive, SteerDrive,
};
use bikecheck::analytic::SteerSample;
use bikecheck::bicycle::{presets, Bicycle};
use serde_json::Value;
use std::f64::consts::{FRAC_PI_2, PI};

fn load(name: &str) -> Value {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn benchmark() -> NonlinearWhipple {
    NonlinearWhipple::from_bicycle(&presets::benchmark()).unwrap()
}

fn num(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_f64().unwrap(),
        Value::String(s) => s.parse().unwrap(),
        other => panic!("not a number: {other}"),
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

const FREE: Drive<'static> = Drive {
    steer: SteerDrive::Free,
    rear: RearDrive::Free,
};

#[test]
fn basu_mandal_table_1_accelerations_and_dependent_rates() {
    let data = load("other_models.json");
    let b = &data["basu_mandal_2007_nonlinear_benchmark"];
    let s = &b["table1_state"];
    let dd = &b["table1_second_derivatives"];
    let g = |v: &Value, k: &str| v[k].as_f64().unwrap();
    let model = benchmark();
    let lam = model.steer_axis_tilt;
    let rr = model.lengths.rr;
    // Basu-Mandal's coordinates in Moore's (the reference's documented conversion).
    let roll = FRAC_PI_2 - g(s, "psi");
    let steer = -g(s, "psif");
    let yaw = -g(s, "theta");
    let pitch_published = PI + lam - g(s, "phi");
    let pitch = model.pitch(roll, steer, lam).unwrap();
    let q = Configuration {
        yaw,
        roll,
        pitch,
        steer,
    };
    let ui = [-g(s, "psid"), -g(s, "betard"), -g(s, "psifd")];
    let e = model.evaluate(&q, ui, &Inputs::default()).unwrap();
    let (u, du) = (e.rates, e.accelerations);
    let (s3, c3) = yaw.sin_cos();
    let (s4, c4) = roll.sin_cos();
    let (u3, u4) = (u[YAW], u[ROLL]);
    let (du3, du4) = (du[YAW], du[ROLL]);
    // Rear hub position in Basu-Mandal's frame and its derivatives.
    let xd = rr * (c3 * s4 * u3 + s3 * c4 * u4) - u[X];
    let yd = rr * (-s3 * s4 * u3 + c3 * c4 * u4) + u[Y];
    let zd = -rr * s4 * u4;
    let xdd = rr
        * (-s3 * s4 * u3 * u3 + 2.0 * c3 * c4 * u3 * u4 + c3 * s4 * du3 - s3 * s4 * u4 * u4
            + s3 * c4 * du4)
        - du[X];
    let ydd = rr
        * (-c3 * s4 * u3 * u3 - 2.0 * s3 * c4 * u3 * u4 - s3 * s4 * du3 - c3 * s4 * u4 * u4
            + c3 * c4 * du4)
        + du[Y];
    let zdd = -rr * (c4 * u4 * u4 + s4 * du4);
    let rates = [
        ("xd", xd),
        ("yd", yd),
        ("zd", zd),
        ("thetad", -u3),
        ("phid", -u[PITCH]),
        ("betafd", -u[FRONT_WHEEL]),
    ];
    let accels = [
        ("xdd", xdd),
        ("ydd", ydd),
        ("zdd", zdd),
        ("thetadd", -du3),
        ("psidd", -du4),
        ("phidd", -du[PITCH]),
        ("psifdd", -du[STEER]),
        ("betardd", -du[REAR_WHEEL]),
        ("betafdd", -du[FRONT_WHEEL]),
    ];
    let mut worst: f64 = 0.0;
    for (k, v) in rates {
        let r = rel(v, g(s, k));
        eprintln!(
            "  {k:8} {v:+.13e}  published {:+.13e}  rel {r:.1e}",
            g(s, k)
        );
        worst = worst.max(r);
    }
    let mut worst_acc: f64 = 0.0;
    for (k, v) in accels {
        let r = rel(v, g(dd, k));
        eprintln!(
            "  {k:8} {v:+.13e}  published {:+.13e}  rel {r:.1e}",
            g(dd, k)
        );
        worst_acc = worst_acc.max(r);
    }
    eprintln!(
        "Basu-Mandal Table 1: pitch {:.1e} abs, dependent rates {worst:.1e}, second derivatives {worst_acc:.1e} relative",
        (pitch - pitch_published).abs()
    );
    assert!((pitch - pitch_published).abs() < 1e-12);
    assert!((rr * c4 - g(s, "z")).abs() < 1e-12);
    assert!(worst < 1e-10, "dependent rates {worst:e}");
    assert!(worst_acc < 1e-10, "second derivatives {worst_acc:e}");
    // The auxiliary vertical rate of the rear contact is zero in any motion.
    assert!(u[Z].abs() < 1e-15 && du[Z].abs() < 1e-12);
}

/// Richardson-extrapolated central difference of `f` at 0 (error O(h^4)): the test's own
/// numerical Jacobian of the exact model.
fn derivative(f: &dyn Fn(f64) -> [f64; 2], h: f64) -> [f64; 2] {
    let c = |h: f64| {
        let (a, b) = (f(h), f(-h));
        [(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h)]
    };
    let (d1, d2) = (c(h), c(h / 2.0));
    [(4.0 * d2[0] - d1[0]) / 3.0, (4.0 * d2[1] - d1[1]) / 3.0]
}

/// The linear coefficients of the nonlinear model at upright steady rolling at speed `v`:
/// `M` from the response to unit torques (exact: the accelerations are linear in the
/// torques), `K(v)` and `D(v)` from its Jacobian.
fn linearised(model: &NonlinearWhipple, v: f64) -> ([[f64; 2]; 2], [[f64; 2]; 2], [[f64; 2]; 2]) {
    let lam = model.steer_axis_tilt;
    let rear = -v / model.lengths.rr;
    // Roll and steer accelerations for a state and torques, rear wheel at constant rate.
    let acc = |roll: f64, steer: f64, roll_rate: f64, steer_rate: f64, t: [f64; 2]| {
        let pitch = model.pitch(roll, steer, lam).unwrap();
        let q = Configuration {
            yaw: 0.0,
            roll,
            pitch,
            steer,
        };
        let inputs = Inputs {
            roll_torque: t[0],
            rear_wheel: Axis::Prescribed(0.0),
            steer: Axis::Free(t[1]),
        };
        let e = model
            .evaluate(&q, [roll_rate, rear, steer_rate], &inputs)
            .unwrap();
        [e.accelerations[ROLL], e.accelerations[STEER]]
    };
    let a_roll_t = acc(0.0, 0.0, 0.0, 0.0, [1.0, 0.0]);
    let a_steer_t = acc(0.0, 0.0, 0.0, 0.0, [0.0, 1.0]);
    let minv = [[a_roll_t[0], a_steer_t[0]], [a_roll_t[1], a_steer_t[1]]];
    let det = minv[0][0] * minv[1][1] - minv[0][1] * minv[1][0];
    let m = [
        [minv[1][1] / det, -minv[0][1] / det],
        [-minv[1][0] / det, minv[0][0] / det],
    ];
    let h = 1e-4;
    let cols = [
        derivative(&|x| acc(x, 0.0, 0.0, 0.0, [0.0; 2]), h),
        derivative(&|x| acc(0.0, x, 0.0, 0.0, [0.0; 2]), h),
        derivative(&|x| acc(0.0, 0.0, x, 0.0, [0.0; 2]), h),
        derivative(&|x| acc(0.0, 0.0, 0.0, x, [0.0; 2]), h),
    ];
    // q'' = -M^-1 (K q + D q')  =>  K = -M J_q, D = -M J_q'.
    let mul = |j0: [f64; 2], j1: [f64; 2]| {
        let mut out = [[0.0; 2]; 2];
        for i in 0..2 {
            out[i][0] = -(m[i][0] * j0[0] + m[i][1] * j0[1]);
            out[i][1] = -(m[i][0] * j1[0] + m[i][1] * j1[1]);
        }
        out
    };
    (m, mul(cols[0], cols[1]), mul(cols[2], cols[3]))
}

/// The linear model built from the nonlinear model's linearisation (M, K0, K2, C1 in place of
/// Appendix A's).
fn linear_from_nonlinear(b: &Bicycle) -> (WhippleModel, f64) {
    let model = NonlinearWhipple::from_bicycle(b).unwrap();
    let linear = WhippleModel::from_bicycle(b).unwrap();
    let g = b.gravity;
    let (m, k_0, _) = linearised(&model, 0.0);
    let v = 5.0;
    let (_, k_v, d_v) = linearised(&model, v);
    let mut out = linear.clone();
    let mut worst: f64 = 0.0;
    for i in 0..2 {
        for j in 0..2 {
            out.m[i][j] = m[i][j];
            out.k0[i][j] = k_0[i][j] / g;
            out.k2[i][j] = (k_v[i][j] - k_0[i][j]) / (v * v);
            out.c1[i][j] = d_v[i][j] / v;
            let scale = |a: [[f64; 2]; 2]| a.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
            for (got, want, sc) in [
                (out.m[i][j], linear.m[i][j], scale(linear.m)),
                (out.k0[i][j], linear.k0[i][j], scale(linear.k0)),
                (out.k2[i][j], linear.k2[i][j], scale(linear.k2)),
                (out.c1[i][j], linear.c1[i][j], scale(linear.c1)),
            ] {
                worst = worst.max((got - want).abs() / sc);
            }
        }
    }
    let det = out.m[0][0] * out.m[1][1] - out.m[0][1] * out.m[1][0];
    out.m_inv = [
        [out.m[1][1] / det, -out.m[0][1] / det],
        [-out.m[1][0] / det, out.m[0][0] / det],
    ];
    (out, worst)
}

#[test]
fn linearisation_reproduces_the_published_benchmark_matrices() {
    let data = load("meijaard2007.json");
    let published = &data["published"]["matrices"]["values"];
    let (lin, vs_appendix) = linear_from_nonlinear(&presets::benchmark());
    let mut worst: f64 = 0.0;
    for (name, got) in [("M", lin.m), ("C1", lin.c1), ("K0", lin.k0), ("K2", lin.k2)] {
        for i in 0..2 {
            for j in 0..2 {
                let want = published[name][i][j].as_f64().unwrap();
                let err = (got[i][j] - want).abs() / want.abs().max(1.0);
                worst = worst.max(err);
            }
        }
    }
    eprintln!(
        "linearised nonlinear model vs published M, C1, K0, K2: {worst:.1e} (relative, floor 1); vs Appendix A: {vs_appendix:.1e}"
    );
    assert!(worst < 1e-8, "{worst:e}");
}

#[test]
fn linearisation_reproduces_table_2_eigenvalues_and_critical_speeds() {
    let data = load("meijaard2007.json");
    let (lin, _) = linear_from_nonlinear(&presets::benchmark());
    let reference = WhippleModel::from_bicycle(&presets::benchmark()).unwrap();
    // Against the published table: the same comparison as the linear model's own test.
    let table = &data["published"]["table2_eigenvalues"]["rows"];
    let mut worst: f64 = 0.0;
    let mut count = 0;
    for v10 in 0..=100 {
        let v = v10 as f64 * 0.1;
        let a = lin.eigenvalues(v);
        let b = reference.eigenvalues(v);
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max((x.re - y.re).abs().max((x.im - y.im).abs()));
            count += 1;
        }
    }
    eprintln!("eigenvalues 0-10 m/s (101 speeds, {count} values): linearised nonlinear vs linear model max abs {worst:.1e} 1/s");
    assert!(worst < 1e-7, "{worst:e}");
    let mut worst_t: f64 = 0.0;
    for row in table.as_array().unwrap() {
        let v = num(&row["v_m_s"]);
        let ev = lin.eigenvalues(v);
        let pair: Vec<_> = ev.iter().filter(|z| z.im != 0.0).collect();
        let mut real: Vec<f64> = ev.iter().filter(|z| z.im == 0.0).map(|z| z.re).collect();
        real.sort_by(f64::total_cmp);
        assert_eq!(pair.len(), 2, "v = {v}: {ev:?}");
        for (got, want) in [
            (pair[0].re, num(&row["weave_real"])),
            (pair[0].im.abs(), num(&row["weave_imag_abs"])),
            (real[1], num(&row["capsize"])),
            (real[0], num(&row["castor"])),
        ] {
            worst_t = worst_t.max((got - want).abs());
        }
    }
    eprintln!("  vs published Table 2 (11 speeds): max abs {worst_t:.1e} 1/s");
    assert!(worst_t < 1e-7, "{worst_t:e}");
    let (vw, vc) = (lin.weave_speed(), lin.capsize_speed());
    let speeds = &data["published"]["table2a_speeds"]["values"];
    let (pw, pc) = (
        num(&speeds["weave_speed"]["value"]),
        num(&speeds["capsize_speed"]["value"]),
    );
    eprintln!("critical speeds from the linearised nonlinear model: weave {vw:?} (published {pw}), capsize {vc:?} (published {pc})");
    assert!(rel(vw.unwrap(), pw) < 1e-8 && rel(vc.unwrap(), pc) < 1e-8);
}

#[test]
fn linearisation_matches_the_linear_model_for_other_bicycles() {
    // The Huang preset and the TMS scene's bicycle (small wheels: the nonlinear model needs
    // rolling wheels), and a perturbed benchmark with a tilted steer axis and long trail.
    let mut tms = presets::tms();
    tms.rear_wheel.radius = 0.05;
    tms.front_wheel.radius = 0.05;
    let mut odd = presets::benchmark();
    odd.steer_axis_tilt = 0.5;
    odd.trail = 0.2;
    odd.rear_body.ixz = 3.0;
    for b in [presets::huang(), tms, odd] {
        let (_, worst) = linear_from_nonlinear(&b);
        eprintln!(
            "{}: linearised nonlinear vs Appendix A matrices {worst:.1e}",
            b.name
        );
        assert!(worst < 1e-8, "{}: {worst:e}", b.name);
    }
}

fn free_run(v: f64, roll_rate: f64, seconds: f64) -> simulate::NonlinearRun {
    let model = benchmark();
    let init = Initial {
        speed: v,
        roll_rate,
        ..Default::default()
    };
    let dt = 0.001;
    simulate::simulate(&model, &init, FREE, dt, (seconds / dt) as usize + 1).unwrap()
}

#[test]
fn free_runs_conserve_energy_and_keep_the_constraints() {
    for v in [5.0, 6.0] {
        let run = free_run(v, 0.5, 10.0);
        assert!(run.stop.is_none(), "{:?}", run.stop);
        assert_eq!(run.samples.len(), 10_001);
        let e0 = run.samples[0].energy;
        let kinetic = 0.5 * 0.0; // energy is measured from the ground; compare with its scale
        let _ = kinetic;
        let scale = e0.abs();
        let drift = run
            .samples
            .iter()
            .map(|s| (s.energy - e0).abs() / scale)
            .fold(0.0, f64::max);
        let constraint = run
            .samples
            .iter()
            .map(|s| s.constraint_error)
            .fold(0.0, f64::max);
        eprintln!(
            "free run {v} m/s, 10 s: energy drift {drift:.1e} relative, constraints {constraint:.1e}, {} evaluations, {} steps",
            run.evaluations, run.steps
        );
        assert!(drift < 1e-9, "{drift:e}");
        assert!(constraint < 1e-10, "{constraint:e}");
    }
}

#[test]
fn mirrored_start_gives_the_mirrored_trajectory() {
    let model = benchmark();
    let dt = 0.001;
    let init = Initial {
        speed: 4.0,
        roll: 0.1,
        roll_rate: -0.3,
        steer: 0.05,
        steer_rate: 0.2,
    };
    let mirror = Initial {
        roll: -init.roll,
        roll_rate: -init.roll_rate,
        steer: -init.steer,
        steer_rate: -init.steer_rate,
        ..init
    };
    let a = simulate::simulate(&model, &init, FREE, dt, 3001).unwrap();
    let b = simulate::simulate(&model, &mirror, FREE, dt, 3001).unwrap();
    let mut worst: f64 = 0.0;
    for (p, q) in a.samples.iter().zip(&b.samples) {
        for (x, y) in [
            (p.roll, -q.roll),
            (p.steer, -q.steer),
            (p.yaw, -q.yaw),
            (p.y, -q.y),
            (p.x, q.x),
            (p.pitch, q.pitch),
            (p.rear_force.normal, q.rear_force.normal),
        ] {
            worst = worst.max((x - y).abs());
        }
    }
    eprintln!("mirror symmetry over 3 s: {worst:.1e}");
    assert_eq!(a.samples.len(), b.samples.len());
    assert!(worst < 1e-12, "{worst:e}");
}

#[test]
fn standing_bicycle_with_locked_steer_falls_as_the_exact_pendulum() {
    let b = presets::benchmark();
    let model = NonlinearWhipple::from_bicycle(&b).unwrap();
    let mp = b.mass_properties();
    // Rigid rotation about the contact line: T_xx roll'' = m_T g h sin(roll).
    let k = mp.total_mass * b.gravity * mp.height() / mp.txx;
    let locked = |_t: f64| SteerSample::default();
    let drive = Drive {
        steer: SteerDrive::Prescribed {
            signal: &locked,
            breaks: None,
        },
        rear: RearDrive::Free,
    };
    let dt = 0.001;
    let init = Initial {
        roll: 0.01,
        ..Default::default()
    };
    let run = simulate::simulate(&model, &init, drive, dt, 1501).unwrap();
    // Independent: RK4 of the pendulum at a 10 us step.
    let (mut phi, mut w) = (0.01f64, 0.0f64);
    let h = 1e-5;
    let f = |p: f64, w: f64| (w, k * p.sin());
    let mut worst: f64 = 0.0;
    for (i, s) in run.samples.iter().enumerate() {
        if i > 0 {
            for _ in 0..100 {
                let (a1, b1) = f(phi, w);
                let (a2, b2) = f(phi + 0.5 * h * a1, w + 0.5 * h * b1);
                let (a3, b3) = f(phi + 0.5 * h * a2, w + 0.5 * h * b2);
                let (a4, b4) = f(phi + h * a3, w + h * b3);
                phi += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
                w += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
            }
        }
        if phi.abs() > 1.4 {
            break;
        }
        worst = worst.max((s.roll - phi).abs());
        // No yaw, no pitch change, no rolling: a rigid rotation about the contact line.
        assert!(s.yaw.abs() < 1e-12 && s.x.abs() < 1e-12 && s.pitch.abs() < 1e-12);
    }
    eprintln!("standing fall from 0.01 rad to 80 deg vs exact pendulum (k = {k:.4} 1/s^2): max roll error {worst:.1e} rad");
    assert!(worst < 3e-9, "{worst:e}");
}

/// Nonlinear minus linear, relative RMS of roll and steer, from a roll-rate kick `kick`.
fn nonlinear_vs_linear(v: f64, kick: f64, n: usize) -> (f64, f64, f64) {
    let model = benchmark();
    let linear = WhippleModel::from_bicycle(&presets::benchmark()).unwrap();
    let dt = 0.001;
    let init = Initial {
        speed: v,
        roll_rate: kick,
        ..Default::default()
    };
    // Amplitudes of 1e-5 rad: an integrator tolerance far below them (the default's absolute
    // 1e-10 would be 1e-5 relative here).
    let run = simulate::simulate_with_tolerance(&model, &init, FREE, dt, n, 1e-14).unwrap();
    assert!(run.stop.is_none(), "{:?}", run.stop);
    let lin = linear
        .free_response(v, [0.0, 0.0, kick, 0.0], dt, n)
        .unwrap();
    let rms = |a: &[f64]| (a.iter().map(|x| x * x).sum::<f64>() / a.len() as f64).sqrt();
    let roll: Vec<f64> = run.samples.iter().map(|s| s.roll).collect();
    let steer: Vec<f64> = run.samples.iter().map(|s| s.steer).collect();
    let d_roll: Vec<f64> = roll.iter().zip(&lin.roll).map(|(a, b)| a - b).collect();
    let d_steer: Vec<f64> = steer.iter().zip(&lin.steer).map(|(a, b)| a - b).collect();
    let peak = lin.roll.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    (
        rms(&d_roll) / rms(&lin.roll),
        rms(&d_steer) / rms(&lin.steer),
        peak,
    )
}

#[test]
fn small_amplitude_runs_follow_the_linear_model() {
    // At 5 and 7 m/s the bicycle stays small (self-stable, or a slow capsize): the two models
    // agree to 1e-6 over 5 s from a 1e-4 rad/s kick.
    for v in [5.0, 7.0] {
        let (er, es, peak) = nonlinear_vs_linear(v, 1e-4, 5001);
        eprintln!("{v} m/s, kick 1e-4 rad/s, 5 s: nonlinear vs linear roll {er:.1e}, steer {es:.1e} (relative RMS; peak roll {peak:.1e} rad)");
        assert!(er < 1e-6 && es < 1e-6, "{v} m/s: {er:e} {es:e}");
    }
    // At 3 m/s the weave grows (1.7 1/s): the same kick reaches 0.05 rad in 5 s, where the
    // second-order terms are a few 1e-3. The difference is second order in the amplitude: a
    // tenfold smaller kick makes it a hundredfold smaller.
    let (er4, es4, p4) = nonlinear_vs_linear(3.0, 1e-4, 5001);
    let (er5, es5, p5) = nonlinear_vs_linear(3.0, 1e-5, 5001);
    eprintln!("3 m/s, 5 s: kick 1e-4 -> roll {er4:.2e}, steer {es4:.2e} (peak {p4:.1e} rad); kick 1e-5 -> roll {er5:.2e}, steer {es5:.2e} (peak {p5:.1e} rad); ratios {:.1}, {:.1}", er4 / er5, es4 / es5);
    for ratio in [er4 / er5, es4 / es5] {
        assert!((ratio - 100.0).abs() < 5.0, "ratio {ratio}");
    }
    assert!(er5 < 1e-4 && es5 < 2e-4, "{er5:e} {es5:e}");
    let (er, es, _) = nonlinear_vs_linear(3.0, 1e-4, 1001);
    eprintln!("3 m/s, kick 1e-4 rad/s, 1 s: roll {er:.1e}, steer {es:.1e}");
    assert!(er < 1e-6 && es < 1e-6, "{er:e} {es:e}");
}

#[test]
fn a_falling_bicycle_stops_with_a_reason_before_the_singular_steer() {
    // 3 m/s is below the weave speed: after a 0.5 rad/s kick the benchmark bicycle falls and
    // its steer swings toward 90 deg, where the independent speeds become singular.
    let run = free_run(3.0, 0.5, 5.0);
    let stop = run.stop.as_ref().expect("the run must stop");
    let last = run.samples.last().unwrap();
    eprintln!(
        "fall at 3 m/s: stopped at t = {:.3} s (roll {:.1} deg, steer {:.1} deg): {}",
        stop.time,
        last.roll.to_degrees(),
        last.steer.to_degrees(),
        stop.reason
    );
    assert!((stop.time - last.time).abs() < 1e-12);
    assert!(last.roll.is_finite() && last.steer.is_finite());
    assert!(
        stop.reason.contains("steer") || stop.reason.contains("lying"),
        "{}",
        stop.reason
    );
    // Up to the stop the run is sound: energy still conserved.
    let e0 = run.samples[0].energy;
    let drift = run
        .samples
        .iter()
        .map(|s| (s.energy - e0).abs() / e0.abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-8, "{drift:e}");
}

#[test]
fn a_prescribed_steer_history_is_integrated_at_full_order() {
    // A time-dependent input (a sine steer of 0.01 rad at 1 Hz, 4 m/s): the run converges as
    // the tolerance shrinks, at the cost of an eighth-order method (a few hundred evaluations
    // for 1.5 s; a second-order error in the stage times once cost 200,000).
    let model = benchmark();
    let w = std::f64::consts::TAU;
    let sine = |t: f64| SteerSample {
        angle: 0.01 * (w * t).sin(),
        rate: 0.01 * w * (w * t).cos(),
        accel: -0.01 * w * w * (w * t).sin(),
    };
    let drive = Drive {
        steer: SteerDrive::Prescribed {
            signal: &sine,
            breaks: None,
        },
        rear: RearDrive::Free,
    };
    let init = Initial {
        speed: 4.0,
        steer_rate: 0.01 * w,
        ..Default::default()
    };
    let run =
        |tol| simulate::simulate_with_tolerance(&model, &init, drive, 0.001, 1501, tol).unwrap();
    let (a, b) = (run(1e-10), run(1e-13));
    let diff = a
        .samples
        .iter()
        .zip(&b.samples)
        .map(|(p, q)| (p.roll - q.roll).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "prescribed sine steer, 1.5 s: {} evaluations at 1e-10, {} at 1e-13; roll difference {diff:.1e} rad (final roll {:.4} rad)",
        a.evaluations,
        b.evaluations,
        a.samples.last().unwrap().roll
    );
    assert!(diff < 1e-8, "{diff:e}");
    assert!(a.evaluations < 2000, "{}", a.evaluations);
    // The steer follows the signal exactly and the needed torque is reported.
    let s = &a.samples[700];
    assert!((s.steer - sine(0.7).angle).abs() < 1e-15);
    assert!(s.steer_torque.is_finite() && s.steer_torque != 0.0);
}

#[test]
fn the_torques_it_returns_do_the_work_its_energy_gains() {
    // Prescribed sine steer with the rear wheel at constant spin: the model returns the steer
    // and drive torques the motion needs. Their power, integrated, must equal the energy change
    // (the constraint forces do no work).
    let model = benchmark();
    let w = std::f64::consts::TAU;
    let sine = |t: f64| SteerSample {
        angle: 0.02 * (w * t).sin(),
        rate: 0.02 * w * (w * t).cos(),
        accel: -0.02 * w * w * (w * t).sin(),
    };
    let drive = Drive {
        steer: SteerDrive::Prescribed {
            signal: &sine,
            breaks: None,
        },
        rear: RearDrive::ConstantSpeed,
    };
    let init = Initial {
        speed: 5.0,
        steer_rate: 0.02 * w,
        ..Default::default()
    };
    let dt = 0.0005;
    // With the steer prescribed the bicycle cannot balance: 1 s, before it leans far.
    let run = simulate::simulate(&model, &init, drive, dt, 2001).unwrap();
    assert!(run.stop.is_none(), "{:?}", run.stop);
    let power = |s: &simulate::NonlinearSample| {
        s.steer_torque * s.steer_rate + s.drive_torque * s.rear_wheel_rate
    };
    let mut work = 0.0;
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for p in run.samples.windows(2) {
        work += 0.5 * dt * (power(&p[0]) + power(&p[1]));
        let gained = p[1].energy - run.samples[0].energy;
        worst = worst.max((gained - work).abs());
        scale = scale.max(gained.abs());
    }
    let rate0 = run.samples[0].rear_wheel_rate;
    let drift = run
        .samples
        .iter()
        .map(|s| (s.rear_wheel_rate - rate0).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "power balance over 1 s: energy change up to {scale:.3e} J, |change - work| <= {worst:.1e} J; rear wheel rate held to {drift:.1e} rad/s"
    );
    assert!(scale > 0.01, "the test must move energy: {scale}");
    // The trapezoidal rule's error at 0.5 ms is about 1e-5 J here.
    assert!(worst < 3e-5, "{worst:e}");
    assert!(drift < 1e-12);
}
