//! Validation of the rapier engine (release mode) against independent references: an exact
//! nonlinear pendulum integrated here with RK4, Meijaard et al. (2007) Table 2 eigenvalues,
//! conservation of energy, and the inputs' own targets.

use bikecheck::bicycle::presets;
use bikecheck::engine::*;
use nalgebra::{DMatrix, Matrix4};

/// Run the benchmark bicycle for `t_end` s with a fixed steer input; every state, t = 0 first.
fn run(init: InitialState, s: EngineSettings, t_end: f64, steer: SteerInput) -> Vec<EngineState> {
    let b = presets::benchmark();
    let mut e = Engine::new(&b, &s, &init).expect("engine");
    e.set_steer(steer);
    let mut out = vec![e.state()];
    let n = (t_end / s.dt).round() as usize;
    for _ in 0..n {
        e.step().expect("step");
        out.push(e.state());
    }
    out
}

fn kick(speed: f64) -> InitialState {
    InitialState {
        speed,
        roll_rate: 0.05,
        ..Default::default()
    }
}

/// Continuous-time eigenvalues (re, im) of the best linear map x_{k+1} = A x_k fitted by least
/// squares to the sampled (roll, steer, roll rate, steer rate) history (dynamic mode
/// decomposition): model-free, so it measures the engine's own modes.
fn fitted_eigenvalues(h: &[EngineState], every: usize, dt: f64) -> Vec<(f64, f64)> {
    let xs: Vec<[f64; 4]> = h
        .iter()
        .step_by(every)
        .map(|s| [s.roll, s.steer, s.roll_rate, s.steer_rate])
        .collect();
    let n = xs.len() - 1;
    let x = DMatrix::from_fn(4, n, |i, j| xs[j][i]);
    let y = DMatrix::from_fn(4, n, |i, j| xs[j + 1][i]);
    let xxt = &x * x.transpose();
    let a = (&y * x.transpose()) * xxt.try_inverse().expect("rank");
    let a4 = Matrix4::from_fn(|i, j| a[(i, j)]);
    let ts = dt * every as f64;
    a4.complex_eigenvalues()
        .iter()
        .map(|mu| {
            let l = mu.ln() / ts;
            (l.re, l.im)
        })
        .collect()
}

/// The complex pair with positive imaginary part.
fn weave(eigs: &[(f64, f64)]) -> (f64, f64) {
    *eigs
        .iter()
        .filter(|e| e.1 > 0.1)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("weave")
}

#[test]
fn tms_preset_is_unsupported_and_names_the_field() {
    let r = Engine::new(
        &presets::tms(),
        &EngineSettings::default(),
        &InitialState::default(),
    );
    match r {
        Err(EngineError::Unsupported { field, value, why }) => {
            eprintln!("tms: {field} = {value}: {why}");
            assert_eq!(field, "rR");
            assert_eq!(value, 0.0);
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("TMS must be rejected"),
    }
}

#[test]
fn standing_bicycle_falls_like_the_exact_pendulum() {
    let b = presets::benchmark();
    let mp = b.mass_properties();
    let (j, mgh) = (mp.txx, mp.total_mass * b.gravity * mp.height());
    let s = EngineSettings::default();
    let phi0 = 5f64.to_radians();
    let init = InitialState {
        roll: phi0,
        ..Default::default()
    };
    let mut e = Engine::new(&b, &s, &init).expect("engine");
    e.set_steer(SteerInput::Angle {
        angle: 0.0,
        rate: 0.0,
    });
    // Reference: J phi'' = m g h sin(phi), RK4 at the engine's step.
    let f = |x: [f64; 2]| [x[1], mgh / j * x[0].sin()];
    let mut x = [phi0, 0.0];
    let mut worst: f64 = 0.0;
    while x[0] < 30f64.to_radians() {
        let h = s.dt;
        let k1 = f(x);
        let k2 = f([x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]]);
        let k3 = f([x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]]);
        let k4 = f([x[0] + h * k3[0], x[1] + h * k3[1]]);
        for i in 0..2 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        e.step().expect("step");
        let rel = (e.state().roll - x[0]).abs() / x[0];
        worst = worst.max(rel);
    }
    eprintln!(
        "pendulum: reached 30 deg at t = {:.3} s, max roll error {:.3} % (engine {:.5} vs {:.5} rad at the end)",
        e.time(),
        100.0 * worst,
        e.state().roll,
        x[0]
    );
    assert!(worst < 0.01);
}

#[test]
fn weave_grows_at_3_m_s_with_the_linear_weave_eigenvalue() {
    let s = EngineSettings::default();
    let h = run(kick(3.0), s, 1.5, SteerInput::Free);
    let eigs = fitted_eigenvalues(&h, 10, s.dt);
    let (re, im) = weave(&eigs);
    let (re0, im0) = (1.70675605663975, 2.31582447384325);
    eprintln!(
        "weave at 3 m/s: engine {re:.4} +- {im:.4} i vs Meijaard {re0:.4} +- {im0:.4} i (freq error {:.3} %, growth error {:.2} %); all fitted {eigs:.3?}; max |roll| {:.3}",
        100.0 * (im - im0).abs() / im0,
        100.0 * (re - re0).abs() / re0,
        h.iter().map(|s| s.roll.abs()).fold(0.0, f64::max)
    );
    assert!((im - im0).abs() / im0 < 0.01);
    assert!(re > 0.0);
}

#[test]
fn lean_decays_at_5_m_s_and_lateral_slip_is_small() {
    let s = EngineSettings::default();
    let h = run(kick(5.0), s, 6.0, SteerInput::Free);
    let eigs = fitted_eigenvalues(&h[..3000], 10, s.dt);
    let (re, im) = weave(&eigs);
    let peak_early = h[..1500]
        .iter()
        .map(|s| s.roll_rate.abs())
        .fold(0.0, f64::max);
    let peak_late = h[4500..]
        .iter()
        .map(|s| s.roll_rate.abs())
        .fold(0.0, f64::max);
    let rms = |f: &dyn Fn(&EngineState) -> f64| {
        (h.iter().map(|s| f(s).powi(2)).sum::<f64>() / h.len() as f64).sqrt()
    };
    let slip_r = rms(&|s| s.rear_slip[0]);
    let slip_f = rms(&|s| s.front_slip[0]);
    eprintln!(
        "5 m/s: weave {re:.4} +- {im:.4} i (Meijaard -0.7753 +- 4.4649 i); roll-rate peak {peak_early:.4} -> {peak_late:.5} rad/s; lateral slip RMS rear {:.4} front {:.4} mm/s; all fitted {eigs:.3?}",
        1e3 * slip_r,
        1e3 * slip_f
    );
    assert!(re < 0.0);
    assert!(peak_late < 0.2 * peak_early);
    assert!(slip_r < 1e-3 && slip_f < 1e-3);
}

#[test]
fn capsize_grows_slowly_at_7_m_s() {
    let s = EngineSettings::default();
    let h = run(kick(7.0), s, 8.0, SteerInput::Free);
    // After the weave (-2.14 1/s) has died out the roll is the capsize mode: fit its rate.
    let (t1, t2) = (4.0, 8.0);
    let at = |t: f64| h[(t / s.dt).round() as usize].roll;
    let rate = (at(t2) / at(t1)).abs().ln() / (t2 - t1);
    eprintln!(
        "capsize at 7 m/s: roll {:.5} -> {:.5} rad, rate {rate:.4} 1/s (Meijaard +0.10268)",
        at(t1),
        at(t2)
    );
    assert!(rate > 0.0 && at(t1).signum() == at(t2).signum());
    assert!((rate - 0.10268170574766).abs() / 0.10268170574766 < 0.05);
}

#[test]
fn upright_without_kick_stays_upright_for_10_s() {
    let s = EngineSettings::default();
    let h = run(
        InitialState {
            speed: 5.0,
            ..Default::default()
        },
        s,
        10.0,
        SteerInput::Free,
    );
    let max_roll = h.iter().map(|s| s.roll.abs()).fold(0.0, f64::max);
    // The engine's normal forces against the static lever rule of `static_wheel_loads`.
    let b = presets::benchmark();
    let (n_rear, n_front) = b
        .mass_properties()
        .static_wheel_loads(b.wheelbase, b.gravity);
    let weight = n_rear + n_front;
    let end = h.last().unwrap();
    let err_n = ((end.front_normal_force - n_front).abs() / n_front)
        .max((end.rear_normal_force - (weight - n_front)).abs() / (weight - n_front));
    eprintln!(
        "upright 10 s at 5 m/s: max |roll| {max_roll:.2e} rad; normal forces {:.3} / {:.3} N vs lever rule {:.3} / {:.3} N ({:.3} %)",
        end.rear_normal_force,
        end.front_normal_force,
        weight - n_front,
        n_front,
        100.0 * err_n
    );
    assert!(max_roll < 1e-6);
    assert!(err_n < 1e-3);
}

#[test]
fn free_rolling_conserves_energy() {
    let s = EngineSettings::default();
    let h = run(kick(5.0), s, 60.5, SteerInput::Free);
    // The first 0.5 s settles the tyres into rapier's compliant contact (about 0.09 mm, 0.08 J
    // of potential energy): measure the drift over the full simulated minute after it.
    let k = 500;
    let e0 = h[k].energy;
    let drift = h[k..]
        .iter()
        .map(|s| (s.energy - e0).abs())
        .fold(0.0, f64::max);
    let end = h.last().unwrap();
    eprintln!(
        "energy: E0 {e0:.4} J (settling from {:.4} J), max drift over 60 s {drift:.3e} J = {:.2e} relative; speed at 60.5 s {:.5} m/s",
        h[0].energy,
        drift / e0,
        end.speed
    );
    assert!(drift / e0 < 1e-5);
}

/// Track 0.05 sin(2 pi t) rad for 1 s at 5 m/s with the rear wheel speed held; returns the RMS
/// tracking error relative to the signal's RMS, the worst relative wheel-rate error and the
/// roll history.
fn track_sine(servo: SteerServo) -> (f64, f64, Vec<f64>) {
    let s = EngineSettings {
        drive: Drive::ConstantRearWheelSpeed,
        steer_servo: servo,
        ..Default::default()
    };
    let b = presets::benchmark();
    let init = InitialState {
        speed: 5.0,
        ..Default::default()
    };
    let mut e = Engine::new(&b, &s, &init).expect("engine");
    let omega0 = 5.0 / b.rear_wheel.radius;
    let w = 2.0 * std::f64::consts::PI;
    let (mut err2, mut sig2, mut worst_speed) = (0.0, 0.0, 0.0f64);
    let mut roll = vec![];
    // One period: the prescribed steer does not balance, so the bicycle capsizes after it.
    let n = 1000;
    for _ in 0..n {
        let t = e.time() + s.dt;
        let angle = 0.05 * (w * t).sin();
        e.set_steer(SteerInput::Angle {
            angle,
            rate: 0.05 * w * (w * t).cos(),
        });
        e.step().expect("step");
        let st = e.state();
        err2 += (st.steer - angle).powi(2);
        sig2 += angle.powi(2);
        worst_speed = worst_speed.max((st.rear_wheel_rate - omega0).abs() / omega0);
        roll.push(st.roll);
    }
    let rel = (err2 / sig2).sqrt();
    eprintln!(
        "steer tracking ({servo:?}) RMS error {:.4} % of the signal; rear wheel rate error max {:.2e} %; final steer torque {:.3} N m, drive torque {:.3} N m, roll {:.3} rad",
        100.0 * rel,
        100.0 * worst_speed,
        e.state().steer_torque,
        e.state().drive_torque,
        e.state().roll
    );
    (rel, worst_speed, roll)
}

#[test]
fn prescribed_steer_and_constant_wheel_speed_are_held() {
    let (rel, worst_speed, roll) = track_sine(SteerServo::Implicit);
    let (rel_k, worst_k, roll_k) = track_sine(SteerServo::Kinematic);
    let droll = roll
        .iter()
        .zip(&roll_k)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "steer servos: implicit RMS error {:.4} %, kinematic {:.2e} %; wheel rate error {:.2e} / {:.2e} %; roll after 1 s {:.4} / {:.4} rad (max difference {droll:.4} rad)",
        100.0 * rel,
        100.0 * rel_k,
        100.0 * worst_speed,
        100.0 * worst_k,
        roll.last().unwrap(),
        roll_k.last().unwrap()
    );
    assert!(rel < 1e-3);
    assert!(worst_speed < 1e-4);
}

#[test]
fn measured_steer_torque_is_the_applied_torque() {
    // The steer torque is measured from the front assembly's angular-momentum balance, so a
    // known applied torque must come back out of it.
    let b = presets::benchmark();
    let mut e = Engine::new(&b, &EngineSettings::default(), &kick(5.0)).expect("engine");
    e.set_steer(SteerInput::Torque(0.5));
    // The first step is skipped: in it the tyres load rapier's compliant contact from zero
    // (normal force 71 N instead of 309 N) and the balance is off by about 1.7 N m.
    e.step().expect("step");
    let mut worst: f64 = 0.0;
    for _ in 0..500 {
        e.step().expect("step");
        worst = worst.max((e.state().steer_torque - 0.5).abs());
    }
    let mut free = Engine::new(&b, &EngineSettings::default(), &kick(5.0)).expect("engine");
    let mut worst_free: f64 = 0.0;
    free.step().expect("step");
    for _ in 0..500 {
        free.step().expect("step");
        worst_free = worst_free.max(free.state().steer_torque.abs());
    }
    eprintln!("measured steer torque: applied 0.5 N m, max error {worst:.2e} N m; free steer max {worst_free:.2e} N m");
    assert!(worst < 0.01 && worst_free < 0.01);
}

#[test]
fn absurd_steer_torque_stops_with_a_non_finite_error() {
    let b = presets::benchmark();
    let mut e = Engine::new(&b, &EngineSettings::default(), &kick(5.0)).expect("engine");
    e.set_steer(SteerInput::Torque(1e12));
    let mut result = Ok(());
    for _ in 0..10_000 {
        result = e.step();
        if result.is_err() {
            break;
        }
    }
    match result {
        Err(EngineError::NonFinite { time, state }) => {
            eprintln!(
                "absurd torque: stopped at t = {time} s: {}",
                &state[..state.len().min(200)]
            );
            assert!(e.step().is_err(), "stays stopped");
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    // A non-finite input is caught too.
    let mut e = Engine::new(&b, &EngineSettings::default(), &kick(5.0)).expect("engine");
    e.set_steer(SteerInput::Torque(f64::NAN));
    assert!(matches!(e.step(), Err(EngineError::NonFinite { .. })));
}

#[test]
fn initial_state_rolls_without_slip_and_matches_the_geometry() {
    use bikecheck::bicycle::geometry::{pitch_for_contact, pose, Configuration, FrameGeometry};
    let b = presets::benchmark();
    let init = InitialState {
        speed: 4.0,
        roll: 0.1,
        roll_rate: 0.3,
        steer: 0.2,
        steer_rate: -0.4,
    };
    for crown in [0.0, 0.02] {
        // The build's own initial state, before the contacts are settled into their
        // equilibrium depth (which moves the tyres by micrometres).
        let s = EngineSettings {
            tyre_crown_radius: crown,
            settle_contacts: false,
            ..Default::default()
        };
        let e = Engine::new(&b, &s, &init).expect("engine");
        let st = e.state();
        let worst_slip = st
            .rear_slip
            .iter()
            .chain(&st.front_slip)
            .fold(0.0f64, |m, x| m.max(x.abs()));
        eprintln!(
            "initial state (crown {crown} m): slip max {worst_slip:.1e} m/s, roll {:.6} steer {:.6} rates {:.6} {:.6}, speed {:.6}, yaw rate {:.5} rad/s, contact heights {:.1e} {:.1e} m",
            st.roll, st.steer, st.roll_rate, st.steer_rate, st.speed, st.yaw_rate, st.rear_contact[2], st.front_contact[2]
        );
        assert!(worst_slip < 1e-10);
        for (got, want) in [
            (st.roll, init.roll),
            (st.steer, init.steer),
            (st.roll_rate, init.roll_rate),
            (st.steer_rate, init.steer_rate),
            (st.speed, init.speed),
            (st.rear_contact[2], 0.0),
            (st.front_contact[2], 0.0),
        ] {
            assert!((got - want).abs() < 1e-10, "{got} vs {want}");
        }
        // Turning right (steer > 0) at speed turns the heading right.
        assert!(st.yaw_rate > 0.0);
        if crown == 0.0 {
            // The multibody is placed exactly where geometry::pose puts the bicycle.
            let geo = FrameGeometry::of(&b);
            let pitch = pitch_for_contact(&geo, init.roll, init.steer).expect("contact");
            let q = Configuration {
                roll: init.roll,
                steer: init.steer,
                pitch,
                ..Default::default()
            };
            let want = pose(&geo, &q);
            let got = e.pose();
            for (g, w) in [
                (got.rear_frame, want.rear_frame),
                (got.front_frame, want.front_frame),
            ] {
                assert!((g.translation.vector - w.translation.vector).norm() < 1e-12);
                assert!(g.rotation.angle_to(&w.rotation) < 1e-12);
            }
            assert!((got.front_contact - want.front_contact).norm() < 1e-12);
        }
    }
}

#[test]
fn toroidal_tyre_rolls_and_stays_self_stable_at_5_m_s() {
    let s = EngineSettings {
        tyre_crown_radius: 0.02,
        ..Default::default()
    };
    let h = run(kick(5.0), s, 6.0, SteerInput::Free);
    let eigs = fitted_eigenvalues(&h[..3000], 10, s.dt);
    let (re, im) = weave(&eigs);
    let late = h[4500..]
        .iter()
        .map(|s| s.roll_rate.abs())
        .fold(0.0, f64::max);
    eprintln!(
        "crown 20 mm at 5 m/s: weave {re:.4} +- {im:.4} i; late roll-rate peak {late:.5} rad/s"
    );
    assert!(re < 0.0 && late < 0.01);
}

/// Accuracy and cost against the number of substeps (run with --ignored --nocapture).
#[test]
#[ignore]
fn substep_study() {
    for (dt, sub) in [
        (1e-3, 1),
        (1e-3, 2),
        (1e-3, 4),
        (1e-3, 8),
        (2e-3, 4),
        (5e-4, 4),
    ] {
        let s = EngineSettings {
            dt,
            substeps: sub,
            ..Default::default()
        };
        let t0 = std::time::Instant::now();
        let h3 = run(kick(3.0), s, 1.5, SteerInput::Free);
        let el = t0.elapsed().as_secs_f64() / h3.len() as f64;
        let e3 = weave(&fitted_eigenvalues(&h3, (0.01 / dt) as usize, dt));
        let h5 = run(kick(5.0), s, 3.0, SteerInput::Free);
        let e5 = weave(&fitted_eigenvalues(&h5, (0.01 / dt) as usize, dt));
        let k = (0.5 / dt) as usize;
        let drift = h5[k..]
            .iter()
            .map(|x| (x.energy - h5[k].energy).abs())
            .fold(0.0, f64::max)
            / h5[k].energy;
        eprintln!("dt {dt:e} x{sub}: {:.1} us/step; weave3 {:.4}+{:.4}i (err {:.3} %), weave5 {:.4}+{:.4}i, energy drift 2.5 s {:.2e}",
            el * 1e6, e3.0, e3.1, 100.0 * (e3.1 - 2.31582447384325).abs() / 2.31582447384325, e5.0, e5.1, drift);
    }
}

#[test]
fn bad_settings_are_rejected() {
    let b = presets::benchmark();
    let init = InitialState::default();
    for s in [
        EngineSettings {
            dt: 0.0,
            ..Default::default()
        },
        EngineSettings {
            substeps: 0,
            ..Default::default()
        },
        EngineSettings {
            friction: f64::NAN,
            ..Default::default()
        },
        EngineSettings {
            tyre_crown_radius: 0.5,
            ..Default::default()
        },
    ] {
        assert!(matches!(
            Engine::new(&b, &s, &init),
            Err(EngineError::InvalidSetting { .. })
        ));
    }
    let bad = InitialState {
        roll: f64::INFINITY,
        ..Default::default()
    };
    assert!(Engine::new(&b, &EngineSettings::default(), &bad).is_err());
}

#[test]
fn huang_preset_runs() {
    // Vertical steer axis, zero trail, light wheels: not self-stable, but it must simulate.
    let b = presets::huang();
    let mut e = Engine::new(&b, &EngineSettings::default(), &kick(5.0)).expect("engine");
    for _ in 0..1000 {
        e.step().expect("step");
    }
    let st = e.state();
    eprintln!(
        "huang after 1 s: roll {:.4} steer {:.4} speed {:.4}",
        st.roll, st.steer, st.speed
    );
    assert!(st.speed > 4.9 && st.constraint_error < 1e-9);
}

/// Speed in [lo, hi] where `f` changes sign, by bisection.
fn bisect(mut lo: f64, mut hi: f64, iters: usize, f: impl Fn(f64) -> f64) -> f64 {
    let f_lo = f(lo);
    for _ in 0..iters {
        let mid = 0.5 * (lo + hi);
        if f(mid).signum() == f_lo.signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn weave_and_capsize_speeds_match_meijaard() {
    let s = EngineSettings::default();
    // Weave speed: where the fitted weave pair's real part crosses zero.
    let weave_re = |v: f64| {
        let h = run(kick(v), s, 3.0, SteerInput::Free);
        weave(&fitted_eigenvalues(&h, 10, s.dt)).0
    };
    // Capsize speed: where the fitted real mode nearest zero (the capsize mode) crosses zero.
    let capsize = |v: f64| {
        let h = run(kick(v), s, 4.0, SteerInput::Free);
        let eigs = fitted_eigenvalues(&h, 10, s.dt);
        eigs.iter()
            .filter(|e| e.1.abs() < 1e-9)
            .map(|e| e.0)
            .min_by(|a, b| a.abs().total_cmp(&b.abs()))
            .expect("real mode")
    };
    let vw = bisect(4.0, 4.6, 9, weave_re);
    let vc = bisect(5.6, 6.6, 9, capsize);
    let (vw0, vc0) = (4.29238253634111, 6.02426201538837);
    eprintln!(
        "weave speed {vw:.4} m/s vs {vw0:.4} ({:+.2} %), capsize speed {vc:.4} vs {vc0:.4} ({:+.2} %)",
        100.0 * (vw - vw0) / vw0,
        100.0 * (vc - vc0) / vc0
    );
    assert!((vw - vw0).abs() / vw0 < 0.005);
    assert!((vc - vc0).abs() / vc0 < 0.01);
}

#[test]
fn the_reported_energy_at_t0_is_the_exact_energy_of_the_initial_state() {
    // Before the fix the t = 0 energy left out 0.735 roll_rate^2 J (the multibody's body
    // jacobians put each link's mass centre at its origin until rapier's first step computed
    // the mass properties). The exact nonlinear model's energy of the same state is the
    // independent reference; from the first step on the two agreed already.
    use bikecheck::analytic::whipple_nonlinear::simulate::{self, Initial};
    use bikecheck::analytic::whipple_nonlinear::{Drive, NonlinearWhipple, RearDrive, SteerDrive};
    let b = presets::benchmark();
    let model = NonlinearWhipple::from_bicycle(&b).unwrap();
    let free = Drive {
        steer: SteerDrive::Free,
        rear: RearDrive::Free,
    };
    for (roll_rate, steer_rate, roll) in [(0.5, 0.0, 0.0), (1.0, 0.3, 0.1), (0.0, -0.5, 0.0)] {
        // Exactly the initial state (the settled contacts sink it by micrometres).
        let e = Engine::new(
            &b,
            &EngineSettings {
                settle_contacts: false,
                ..Default::default()
            },
            &InitialState {
                speed: 5.0,
                roll,
                roll_rate,
                steer_rate,
                ..Default::default()
            },
        )
        .unwrap();
        let init = Initial {
            speed: 5.0,
            roll,
            roll_rate,
            steer_rate,
            ..Default::default()
        };
        let exact = simulate::simulate(&model, &init, free, 0.001, 1)
            .unwrap()
            .samples[0]
            .energy;
        let got = e.state().energy;
        eprintln!("t = 0 energy, roll rate {roll_rate}, steer rate {steer_rate}, roll {roll}: engine {got:.9} J, exact {exact:.9} J");
        assert!((got - exact).abs() < 1e-9 * exact.abs(), "{got} vs {exact}");
    }
}

#[test]
fn the_start_is_in_contact_equilibrium() {
    // Released exactly on the ground, the tyres first sink into rapier's soft contact: the
    // first step carried a quarter of the load (roll acceleration 76 % low), and a self-stable
    // run lost 4e-5 of its energy settling. With the contacts settled at t = 0 (the default)
    // the first step's roll acceleration and contact forces are those of the exact model, and
    // the self-stable run keeps its energy.
    use bikecheck::analytic::whipple_nonlinear::simulate::{self, Initial};
    use bikecheck::analytic::whipple_nonlinear::{Drive, NonlinearWhipple, RearDrive, SteerDrive};
    let b = presets::benchmark();
    let model = NonlinearWhipple::from_bicycle(&b).unwrap();
    let free = Drive {
        steer: SteerDrive::Free,
        rear: RearDrive::Free,
    };
    let dt = 0.001;
    let first_step = |settle: bool| {
        let s = EngineSettings {
            settle_contacts: settle,
            ..Default::default()
        };
        let init = InitialState {
            speed: 5.0,
            roll: 0.2,
            ..Default::default()
        };
        let mut e = Engine::new(&b, &s, &init).unwrap();
        let s0 = e.state();
        e.step().unwrap();
        let s1 = e.state();
        let nl = simulate::simulate(
            &model,
            &Initial {
                speed: 5.0,
                roll: 0.2,
                ..Default::default()
            },
            free,
            dt,
            2,
        )
        .unwrap();
        let exact = (nl.samples[1].roll_rate - nl.samples[0].roll_rate) / dt;
        let got = (s1.roll_rate - s0.roll_rate) / dt;
        let normal = [
            s1.rear_normal_force / nl.samples[1].rear_force.normal - 1.0,
            s1.front_normal_force / nl.samples[1].front_force.normal - 1.0,
        ];
        (got / exact - 1.0, normal)
    };
    let drift = |settle: bool| {
        let s = EngineSettings {
            settle_contacts: settle,
            ..Default::default()
        };
        let h = run(kick(5.0), s, 5.0, SteerInput::Free);
        let e0 = h[0].energy;
        h.iter()
            .map(|s| (s.energy - e0).abs() / e0)
            .fold(0.0, f64::max)
    };
    let (acc, normal) = first_step(true);
    let (acc_raw, normal_raw) = first_step(false);
    let (d, d_raw) = (drift(true), drift(false));
    eprintln!(
        "start at 0.2 rad, 5 m/s: first-step roll acceleration {:+.2} % of the exact model's (unsettled {:+.1} %), normal forces {:+.2} / {:+.2} % (unsettled {:+.0} / {:+.0} %); 5 s self-stable energy drift {d:.2e} (unsettled {d_raw:.2e})",
        100.0 * acc,
        100.0 * acc_raw,
        100.0 * normal[0],
        100.0 * normal[1],
        100.0 * normal_raw[0],
        100.0 * normal_raw[1]
    );
    assert!(acc.abs() < 0.01, "{acc}");
    assert!(
        normal[0].abs() < 0.02 && normal[1].abs() < 0.02,
        "{normal:?}"
    );
    assert!(d < 1e-6, "{d:e}");
    // The defect the settling removes, measured the same way.
    assert!(acc_raw < -0.5 && d_raw > 1e-5);
}

#[test]
fn the_step_tied_contact_keeps_contact_in_long_runs() {
    // With rapier's single stabilization iteration the step-tied (stiff) contact lost contact
    // in long kicked runs: the normal force alternated between 0 and twice its static value
    // and the tyres slipped at metres per second. The cause was the same unconverged relax
    // pass as the lateral creep; with two iterations (the default) the contact holds.
    let stats = |stabilization_iterations: usize| {
        let s = EngineSettings {
            contact: ContactSoftness::STEP_TIED,
            stabilization_iterations,
            ..Default::default()
        };
        let init = InitialState {
            speed: 6.0,
            roll_rate: 0.5,
            ..Default::default()
        };
        let h = run(init, s, 10.0, SteerInput::Free);
        let late = &h[100..];
        let min_normal = late
            .iter()
            .map(|s| s.rear_normal_force.min(s.front_normal_force))
            .fold(f64::INFINITY, f64::min);
        let max_slip = late
            .iter()
            .flat_map(|s| [s.rear_slip[0].abs(), s.front_slip[0].abs()])
            .fold(0.0, f64::max);
        (min_normal, max_slip)
    };
    let (n1, slip1) = stats(1);
    let (n2, slip2) = stats(EngineSettings::default().stabilization_iterations);
    eprintln!(
        "step-tied contact, 6 m/s, 0.5 rad/s kick, 10 s: smallest normal force {n1:.1} N and largest lateral slip {slip1:.3} m/s with 1 stabilization iteration; {n2:.1} N and {slip2:.4} m/s with the default"
    );
    assert!(
        n1 < 1.0 && slip1 > 0.1,
        "the defect must show with 1 iteration: {n1} {slip1}"
    );
    assert!(n2 > 100.0 && slip2 < 0.01, "{n2} {slip2}");
}
