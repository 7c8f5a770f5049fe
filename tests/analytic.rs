//! Huang's and Astrom's models against closed-form solutions, and the sign conventions.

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
    assert!(tr.steer[100] < 0.02 * (-rate * 0.1).exp() * 1.001);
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
