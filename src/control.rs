//! The rider who only steers: a PD law into the lean through a second-order steer filter,
//! with gains either given or designed by pole placement on Huang's or Astrom's model.
//!
//! `steer_cmd = kp (roll - roll_setpoint) + kd roll_rate` (public signs: leaning right, the
//! rider steers right, into the lean). The rider's arms are a second-order filter,
//! `steer'' = wf^2 (steer_cmd - steer) - 2 zf wf steer'`, so the steer angle is smooth
//! (a stiff steer motor fed with the raw roll rate diverges, see the engine notes) and every
//! model receives the same steer angle, rate and acceleration.

use crate::analytic::astrom::AstromParameters;
use crate::analytic::huang::HuangParameters;
use crate::signal::TimeSignal;

/// PD gains of the rider.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PdGains {
    /// Steer per roll, rad/rad.
    pub kp: f64,
    /// Steer per roll rate, s.
    pub kd: f64,
}

/// The rider: gains, filter and optional roll setpoint.
#[derive(Debug, Clone)]
pub struct Rider {
    /// PD gains.
    pub gains: PdGains,
    /// Filter natural frequency, rad/s.
    pub filter_frequency: f64,
    /// Filter damping ratio.
    pub filter_damping: f64,
    /// Roll setpoint, rad, as a function of time (none: upright).
    pub roll_setpoint: Option<TimeSignal>,
}

impl Rider {
    /// The steer command for a measured roll and roll rate at time `t`.
    pub fn command(&self, t: f64, roll: f64, roll_rate: f64) -> f64 {
        let set = self.roll_setpoint.as_ref().map_or(0.0, |s| s.eval(t)[0]);
        self.gains.kp * (roll - set) + self.gains.kd * roll_rate
    }

    /// Steer acceleration of the filter, rad/s^2.
    pub fn steer_accel(&self, command: f64, steer: f64, steer_rate: f64) -> f64 {
        let w = self.filter_frequency;
        w * w * (command - steer) - 2.0 * self.filter_damping * w * steer_rate
    }
}

/// The filter's own state, advanced with the engine's measurements (one RK4 step with the
/// command held over the step).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FilterState {
    /// Steer angle, rad.
    pub steer: f64,
    /// Steer rate, rad/s.
    pub steer_rate: f64,
}

impl FilterState {
    /// Advance by `dt` toward `command`.
    pub fn advance(&mut self, rider: &Rider, command: f64, dt: f64) {
        let f = |_t: f64, s: &[f64; 2]| [s[1], rider.steer_accel(command, s[0], s[1])];
        let s = crate::analytic::integrate::rk4_step(&f, 0.0, &[self.steer, self.steer_rate], dt);
        self.steer = s[0];
        self.steer_rate = s[1];
    }
}

/// Why gains cannot be designed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot design the rider's gains: {0}")]
pub struct DesignError(pub String);

/// Pole placement on Huang's eq (17) with steer = kp roll + kd roll_rate (filter ignored):
/// `I roll'' + (m v^2 h kd / b) roll' + (m v^2 h kp / b - m g h) roll = 0` matched to
/// `s^2 + 2 zeta wn s + wn^2`.
pub fn design_on_huang(
    p: &HuangParameters,
    speed: f64,
    wn: f64,
    zeta: f64,
) -> Result<PdGains, DesignError> {
    let gain = p.m * speed * speed * p.h / p.b;
    if gain <= 0.0 {
        return Err(DesignError(format!("needs a speed > 0 (got {speed} m/s)")));
    }
    Ok(PdGains {
        kp: (wn * wn * p.ixx + p.m * p.g * p.h) / gain,
        kd: 2.0 * zeta * wn * p.ixx / gain,
    })
}

/// Pole placement on Astrom's model with steer = kp roll + kd roll_rate (filter ignored):
/// `(J + D v kd / b) s^2 + (D v kp / b + m v^2 h kd / b) s + (m v^2 h kp / b - m g h) = 0`
/// matched to `alpha (s^2 + 2 zeta wn s + wn^2)`; linear in (kp, kd).
pub fn design_on_astrom(
    p: &AstromParameters,
    speed: f64,
    wn: f64,
    zeta: f64,
) -> Result<PdGains, DesignError> {
    let v = speed;
    if v <= 0.0 {
        return Err(DesignError(format!("needs a speed > 0 (got {v} m/s)")));
    }
    let (c1, c2) = (p.d * v / p.b, p.m * v * v * p.h / p.b);
    // alpha = J + c1 kd; alpha 2 zeta wn = c1 kp + c2 kd; alpha wn^2 = c2 kp - m g h.
    // Unknowns (kp, kd): [c1, c2 - 2 zeta wn c1] [kp kd]^T = 2 zeta wn J
    //                    [c2, -wn^2 c1]        [kp kd]^T = wn^2 J + m g h
    let (a11, a12, b1) = (c1, c2 - 2.0 * zeta * wn * c1, 2.0 * zeta * wn * p.j);
    let (a21, a22, b2) = (c2, -wn * wn * c1, wn * wn * p.j + p.m * p.g * p.h);
    let det = a11 * a22 - a12 * a21;
    if det.abs() < 1e-12 {
        return Err(DesignError(
            "pole placement on Astrom's model is singular here".into(),
        ));
    }
    let gains = PdGains {
        kp: (b1 * a22 - a12 * b2) / det,
        kd: (a11 * b2 - a21 * b1) / det,
    };
    if p.j + c1 * gains.kd <= 0.0 {
        return Err(DesignError(
            "the designed gains make the closed loop improper".into(),
        ));
    }
    Ok(gains)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bicycle::presets;

    #[test]
    fn huang_design_places_the_poles() {
        let p = HuangParameters::from_bicycle(&presets::huang(), Default::default()).unwrap();
        let (v, wn, z) = (4.0, 3.0, 0.7);
        let g = design_on_huang(&p, v, wn, z).unwrap();
        let k = p.m * v * v * p.h / p.b;
        assert!((k * g.kd / p.ixx - 2.0 * z * wn).abs() < 1e-12);
        assert!(((k * g.kp - p.m * p.g * p.h) / p.ixx - wn * wn).abs() < 1e-12);
    }

    #[test]
    fn astrom_design_places_the_poles() {
        let p = AstromParameters::from_bicycle(&presets::benchmark()).unwrap();
        let (v, wn, z) = (5.0, 4.0, 0.6);
        let g = design_on_astrom(&p, v, wn, z).unwrap();
        let (c1, c2) = (p.d * v / p.b, p.m * v * v * p.h / p.b);
        let a = p.j + c1 * g.kd;
        assert!(((c1 * g.kp + c2 * g.kd) / a - 2.0 * z * wn).abs() < 1e-10);
        assert!(((c2 * g.kp - p.m * p.g * p.h) / a - wn * wn).abs() < 1e-10);
    }
}
