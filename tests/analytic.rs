//! Huang's and Astrom's models against closed-form solutions, the sign conventions, and the
//! residual audit of Huang's equations on synthetic trajectories.

use bikecheck::analytic::astrom::{self, AstromParameters};
use bikecheck::analytic::huang::{self, HuangParameters, InertiaReading, ModelInitial, SteerLaw};
use bikecheck::analytic::SteerSample;
use bikecheck::bicycle::presets;

const DT: f64 = 1e-3;

fn huang_params() -> HuangParameters {
    HuangParameters::from_bicycle(&presets::huang(), InertiaReading::ContactLine).unwrap()
}

fn constant_steer(angle: f64) -> impl Fn(f64) -> SteerSample + Send + Sync {
    move |_t| SteerSample {
        angle,
        rate: 0.0,
        accel: 0.0,
    }
}

fn rel_err(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs().max(1e-300)
}

#[test]
fn huang_eq17_without_steer_is_cosh_sinh() {
    for reading in [InertiaReading::ContactLine, InertiaReading::AsPublished] {
        let p = HuangParameters::from_bicycle(&presets::huang(), reading).unwrap();
        let w = (p.m * p.g * p.h / p.ixx).sqrt();
        let (roll0, rate0) = (0.01, -0.02);
        let init = ModelInitial {
            speed: 4.0,
            roll: roll0,
            roll_rate: rate0,
            steer: 0.0,
        };
        let n = 2001;
        let tr = huang::simulate(&p, &init, SteerLaw::Input, &constant_steer(0.0), DT, n);
        for k in (0..n).step_by(100) {
            let t = k as f64 * DT;
            let want = roll0 * (w * t).cosh() + rate0 / w * (w * t).sinh();
            assert!(
                rel_err(tr.roll[k], want) < 1e-9,
                "t={t} got {} want {want}",
                tr.roll[k]
            );
        }
    }
}

#[test]
fn huang_eq17_constant_steer_has_the_closed_form_particular_solution() {
    let p = huang_params();
    let (v, steer) = (4.0, 0.01);
    let w = (p.m * p.g * p.h / p.ixx).sqrt();
    // I roll'' = m g h roll - (m v^2 h / b) steer: particular roll_p = v^2 steer / (g b).
    let roll_p = v * v * steer / (p.g * p.b);
    let init = ModelInitial {
        speed: v,
        roll: 0.0,
        roll_rate: 0.0,
        steer,
    };
    let tr = huang::simulate(&p, &init, SteerLaw::Input, &constant_steer(steer), DT, 1501);
    for k in (0..1501).step_by(50) {
        let t = k as f64 * DT;
        let want = roll_p + (0.0 - roll_p) * (w * t).cosh();
        assert!(
            (tr.roll[k] - want).abs() <= 1e-9 * want.abs().max(roll_p.abs()),
            "t={t}"
        );
    }
    // Yaw from eq 7: steer right at constant v turns right at v steer / b.
    let yaw_end = tr.yaw[1500];
    assert!(rel_err(yaw_end, v * steer / p.b * 1.5) < 1e-12);
}

#[test]
fn huang_eq19_steer_decays_at_m_v_a_over_iyy() {
    let p = huang_params();
    let v = 4.0;
    let rate = p.m * v * p.a / p.iyy;
    // Pure eq 19 at zero roll, integrated with the shared RK4.
    let f = |_t: f64, s: &[f64; 1]| [huang::steer_rate_eq19(&p, v, 0.0, s[0])];
    let xs = bikecheck::analytic::integrate::integrate(f, [0.02], DT, 101);
    for (k, x) in xs.iter().enumerate() {
        let want = 0.02 * (-rate * k as f64 * DT).exp();
        assert!(rel_err(x[0], want) < 1e-9, "k={k}");
    }
    // The model's Eq19 mode uses the same law.
    let init = ModelInitial {
        speed: v,
        roll: 0.0,
        roll_rate: 0.0,
        steer: 0.02,
    };
    let tr = huang::simulate(&p, &init, SteerLaw::Eq19, &constant_steer(0.0), DT, 101);
    // Here eq 17 leans the bicycle (the steer drives the roll), and eq 19's (1 + delta1^2)
    // slows the decay: d ln(theta)/dt = -rate / (1 + roll^2), so to first order in roll^2
    // the steer ends above the pure exponential by the factor 1 + rate * integral(roll^2 dt)
    // (trapezoid rule on the model's own 1 ms roll samples, measured 2.1e-5 off: the rule's
    // own error; the next order, roll^4 ~ 2e-12, and RK4's are far below it).
    let want = 0.02 * (-rate * 0.1).exp();
    let integral: f64 = tr
        .roll
        .windows(2)
        .map(|w| 0.5 * (w[0] * w[0] + w[1] * w[1]) * DT)
        .sum();
    let excess = tr.steer[100] / want - 1.0;
    let predicted = rate * integral;
    eprintln!(
        "eq 19 steer at 0.1 s: {:.12e} vs pure decay {want:.12e}: excess {excess:.4e}, predicted {predicted:.4e} ({:.1e} relative)",
        tr.steer[100],
        rel_err(excess, predicted)
    );
    assert!(rel_err(excess, predicted) < 5e-5, "{excess} vs {predicted}");
}

#[test]
fn astrom_step_response_is_the_inverse_laplace_transform() {
    let p = AstromParameters::from_bicycle(&presets::benchmark()).unwrap();
    let v = 5.0;
    // Step of delta (Astrom's sign, left) = delta0 at t = 0: public steer = -delta0.
    let delta0 = 0.01;
    let sig = constant_steer(-delta0);
    let n = 1001;
    let k = v * p.d / (p.b * p.j);
    // The steer step is an impulse of roll torque (D V / b) delta0: the roll rate jumps to
    // K delta0 at 0+, which is the initial state given here (the generalised momentum
    // xi = J roll' - (D V / b) delta is continuous through the step: xi(0+) = 0).
    let tr = astrom::simulate(&p, v, 0.0, k * delta0, &sig, DT, n);
    // G(s) = K (s + z) / (s^2 - p^2), K = V D / (b J), z = m V h / D, p^2 = m g h / J;
    // phi(t) = K delta0 [ -z/p^2 + (p+z)/(2p^2) e^{pt} + (z-p)/(2p^2) e^{-pt} ].
    let z = p.m * v * p.h / p.d;
    let pp = (p.m * p.g * p.h / p.j).sqrt();
    for i in (0..n).step_by(50) {
        let t = i as f64 * DT;
        let want = k
            * delta0
            * (-z / (pp * pp)
                + (pp + z) / (2.0 * pp * pp) * (pp * t).exp()
                + (z - pp) / (2.0 * pp * pp) * (-pp * t).exp());
        assert!(
            (tr.roll[i] - want).abs() <= 1e-9 * want.abs().max(1e-6),
            "t={t} {} vs {want}",
            tr.roll[i]
        );
    }
    // A positive (leftward, Astrom's sign) steer leans the bicycle to the right.
    assert!(tr.roll[n - 1] > 0.0);
}

#[test]
fn signs_steer_right_gives_yaw_right_in_every_model() {
    let steer = constant_steer(0.02);
    let v = 4.0;
    let hp = huang_params();
    let tr = huang::simulate(
        &hp,
        &ModelInitial {
            speed: v,
            ..Default::default()
        },
        SteerLaw::Input,
        &steer,
        DT,
        100,
    );
    assert!(tr.yaw[99] > 0.0 && tr.yaw_rate[99] > 0.0);
    assert!(
        tr.y[99] < 0.0,
        "turning right moves toward world -y (right)"
    );
    let ap = AstromParameters::from_bicycle(&presets::huang()).unwrap();
    let tr = astrom::simulate(&ap, v, 0.0, 0.0, &steer, DT, 100);
    assert!(tr.yaw[99] > 0.0 && tr.y[99] < 0.0);
    // Steering right throws the bicycle to the left (centrifugal): roll goes negative.
    assert!(tr.roll[99] < 0.0);
}

#[test]
fn signs_leaning_right_without_steer_falls_further_right() {
    let hp = huang_params();
    let init = ModelInitial {
        speed: 4.0,
        roll: 0.01,
        ..Default::default()
    };
    let tr = huang::simulate(&hp, &init, SteerLaw::Input, &constant_steer(0.0), DT, 500);
    assert!(tr.roll[499] > 0.02 && tr.roll_rate[499] > 0.0);
    let ap = AstromParameters::from_bicycle(&presets::huang()).unwrap();
    let tr = astrom::simulate(&ap, 4.0, 0.01, 0.0, &constant_steer(0.0), DT, 500);
    assert!(tr.roll[499] > 0.02 && tr.roll_rate[499] > 0.0);
}

#[test]
fn reductions_are_the_lumped_whole_bicycle() {
    let b = presets::benchmark();
    let mp = b.mass_properties();
    let hp = HuangParameters::from_bicycle(&b, InertiaReading::AsPublished).unwrap();
    assert_eq!(
        (hp.m, hp.a, hp.h, hp.b),
        (mp.total_mass, mp.x, -mp.z, b.wheelbase)
    );
    assert!((hp.ixx - (mp.txx - mp.total_mass * mp.z * mp.z)).abs() < 1e-12);
    let ap = AstromParameters::from_bicycle(&b).unwrap();
    assert_eq!((ap.j, ap.d), (mp.txx, mp.txz));
    // TMS (zero wheels) is legal for both reductions.
    assert!(HuangParameters::from_bicycle(&presets::tms(), InertiaReading::ContactLine).is_ok());
    assert!(AstromParameters::from_bicycle(&presets::tms()).is_ok());
}

#[test]
fn huang_eq19_yaw_reading_uses_the_yaw_inertia_about_the_mass_centre() {
    use bikecheck::analytic::huang::Eq19Inertia;
    let b = presets::benchmark();
    let mp = b.mass_properties();
    let p = huang_params().with_eq19_inertia(Eq19Inertia::Yaw);
    let pb = HuangParameters::from_bicycle(&b, InertiaReading::ContactLine)
        .unwrap()
        .with_eq19_inertia(Eq19Inertia::Yaw);
    // Parallel-axis theorem about the vertical through the mass centre.
    assert!((pb.izz - (mp.tzz - mp.total_mass * mp.x * mp.x)).abs() < 1e-12);
    // At zero roll the steer decays at m v a / I_zz.
    let v = 4.0;
    let rate = huang::steer_rate_eq19(&p, v, 0.0, 0.01);
    assert!(rel_err(rate, -p.m * v * p.a / p.izz * 0.01) < 1e-12);
}

/// The residual audit of `bikecheck run` (Huang's eqs 17-19 evaluated on a trajectory, roll
/// acceleration by central differences of the roll rate) on synthetic trajectories written
/// here in closed form from the paper's equations, in the public signs (steer right = -theta):
/// one that satisfies an equation exactly must give a zero residual, and one that breaks it by
/// a known term must give that term, sample by sample.
#[test]
fn the_residual_audit_is_zero_on_exact_solutions_and_measures_a_known_defect() {
    use bikecheck::analytic::huang::Eq18Reading;
    use bikecheck::engine::EngineState;
    use bikecheck::run::residual_audit;
    let p = huang_params();
    let (v, dt, n) = (4.0, 1e-3, 2001);
    let time = |k: usize| k as f64 * dt;
    let audit = |f: &dyn Fn(f64) -> EngineState| {
        let states: Vec<EngineState> = (0..n).map(|k| f(time(k))).collect();
        residual_audit(&p, Eq18Reading::FromAlphaY, &states, dt)
    };
    // Every residual here is a sum of closed-form terms, so it is exact to rounding: the
    // central differences of a roll rate of about 0.6 rad/s over 2 ms lose some 1e-14 of the
    // largest term (measured 3e-12 N m of 191 N m), and 1e-13 of the largest term's RMS is
    // the bound throughout.
    let rounding =
        |r: &bikecheck::compare::Residual| 1e-13 * r.term_rms.iter().fold(0.0f64, |m, x| m.max(*x));
    let worst = |a: &[f64], b: &dyn Fn(f64) -> f64| {
        a.iter()
            .enumerate()
            .map(|(k, x)| (x - b(time(k))).abs())
            .fold(0.0, f64::max)
    };

    // Eq 17, I_xx roll'' = m g h roll - (m v^2 h / b) steer: a roll with constant acceleration
    // c (so that central and one-sided differences of its rate are exact) and the steer that
    // balances it at every instant.
    let (roll0, rate0, c) = (0.01, -0.02, 0.3);
    let k_steer = p.m * v * v * p.h / p.b;
    let eq17 = |extra_accel: f64, extra_steer: &dyn Fn(f64) -> f64| {
        audit(&|t: f64| {
            let roll = roll0 + rate0 * t + 0.5 * (c + extra_accel) * t * t;
            let exact_roll = roll0 + rate0 * t + 0.5 * c * t * t;
            EngineState {
                time: t,
                speed: v,
                roll,
                roll_rate: rate0 + (c + extra_accel) * t,
                // Balances the roll of acceleration c (the same roll when extra_accel = 0).
                steer: (p.m * p.g * p.h * exact_roll - p.ixx * c) / k_steer + extra_steer(t),
                ..Default::default()
            }
        })
        .eq17
    };
    let exact = eq17(0.0, &|_| 0.0);
    let scale = p.ixx * c;
    eprintln!(
        "eq 17 exact: relative RMS {:.1e}, worst sample {:.1e} N m, terms {:?}",
        exact.relative_rms,
        worst(&exact.values, &|_| 0.0),
        exact.term_rms
    );
    assert!(exact.relative_rms < 1e-13, "{}", exact.relative_rms);
    assert!(rel_err(exact.term_rms[0], scale.abs()) < 1e-12);
    // A roll acceleration 0.05 rad/s^2 above the balanced one (with the steer kept): the
    // residual is I_xx * 0.05 less the gravity share of the extra lean, m g h * 0.05 t^2 / 2.
    let defect = 0.05;
    let r = eq17(defect, &|_| 0.0);
    let want = |t: f64| p.ixx * defect - p.m * p.g * p.h * 0.5 * defect * t * t;
    let e = worst(&r.values, &want);
    eprintln!(
        "eq 17, roll acceleration off by {defect} rad/s^2: residual RMS {:.6} N m, worst sample error {e:.1e} N m",
        r.rms
    );
    assert!(e < rounding(&r), "{e}");
    // A steer 2 mrad sin(3 t) to the right of the balancing one: the residual is the steer
    // term's share, (m v^2 h / b) * 0.002 sin(3 t), with its sign (steer right leans left).
    let wiggle = |t: f64| 0.002 * (3.0 * t).sin();
    let r = eq17(0.0, &wiggle);
    let e = worst(&r.values, &|t| k_steer * wiggle(t));
    eprintln!(
        "eq 17, steer off by 2 mrad sin(3 t): residual RMS {:.6} N m, worst sample error {e:.1e}",
        r.rms
    );
    assert!(e < rounding(&r), "{e}");

    // Eq 18 (v/b from alpha_y), I_xx (v / b) theta roll' - m g a = 0: a constant roll rate and
    // the steer that balances it; then the front normal force's moment b N_F, which the
    // paper leaves out, is exactly what `eq 18 + b N_F` adds.
    let rate = 0.2;
    let theta = p.m * p.g * p.a * p.b / (p.ixx * v * rate);
    let front = |t: f64| 300.0 + 10.0 * t;
    let r = audit(&|t| EngineState {
        time: t,
        speed: v,
        roll: rate * t,
        roll_rate: rate,
        steer: -theta,
        front_normal_force: front(t),
        rear_normal_force: 600.0,
        ..Default::default()
    });
    eprintln!(
        "eq 18 exact: relative RMS {:.1e}; with b N_F: worst sample error {:.1e} N m",
        r.eq18.relative_rms,
        worst(&r.eq18_with_front_normal.values, &|t| p.b * front(t))
    );
    assert!(r.eq18.relative_rms < 1e-13, "{}", r.eq18.relative_rms);
    assert!(
        worst(&r.eq18_with_front_normal.values, &|t| p.b * front(t))
            < rounding(&r.eq18_with_front_normal)
    );

    // Eq 19, (1 + roll^2) I theta' + m v a theta = 0 at a constant roll: theta decays as
    // exp(-m v a t / ((1 + roll^2) I)). A steer rate 0.01 rad/s to the right of it leaves
    // (1 + roll^2) I * 0.01 (theta' is 0.01 rad/s smaller, theta = -steer).
    let lean = 0.1;
    let i19 = p.eq19_i();
    let k19 = p.m * v * p.a / ((1.0 + lean * lean) * i19);
    let eq19 = |extra_rate: f64| {
        audit(&|t: f64| {
            let theta = 0.02 * (-k19 * t).exp();
            EngineState {
                time: t,
                speed: v,
                roll: lean,
                steer: -theta,
                steer_rate: k19 * theta + extra_rate,
                ..Default::default()
            }
        })
        .eq19
    };
    let exact = eq19(0.0);
    let r = eq19(0.01);
    let want = -(1.0 + lean * lean) * i19 * 0.01;
    let e = worst(&r.values, &|_| want);
    eprintln!(
        "eq 19 exact: relative RMS {:.1e}; steer rate off by 0.01 rad/s: residual {:.6} N m (want {want:.6}), worst sample error {e:.1e}",
        exact.relative_rms, r.rms
    );
    assert!(exact.relative_rms < 1e-13, "{}", exact.relative_rms);
    assert!(e < rounding(&r), "{e}");
}
