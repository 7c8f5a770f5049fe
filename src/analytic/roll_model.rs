//! One driver for every model whose roll obeys a second-order equation with the steer as
//! input: Huang's eq (17), Astrom's model, and the roll row of the linear Whipple model.
//! It runs them either on a steer history (replay of the engine's measured steer, or a
//! prescribed signal) or in closed loop with the scene's rider on the model's own state.

use super::integrate::integrate;
use super::{SteerSignal, Trajectory};
use crate::control::Rider;

/// A model that gives the roll acceleration for a steer history (public convention).
pub trait RollModel: Sync {
    /// Roll acceleration, rad/s^2, given forward speed (m/s), roll (rad), roll rate (rad/s),
    /// steer (rad), steer rate (rad/s) and steer acceleration (rad/s^2).
    fn roll_accel(
        &self,
        speed: f64,
        roll: f64,
        roll_rate: f64,
        steer: f64,
        steer_rate: f64,
        steer_accel: f64,
    ) -> f64;
    /// Yaw rate (rad/s, positive = heading turns right) for a steer and steer rate.
    fn yaw_rate(&self, speed: f64, steer: f64, steer_rate: f64) -> f64;
}

impl RollModel for super::huang::HuangParameters {
    fn roll_accel(&self, v: f64, roll: f64, _: f64, steer: f64, _: f64, _: f64) -> f64 {
        super::huang::roll_accel_eq17(self, v, roll, steer)
    }
    fn yaw_rate(&self, v: f64, steer: f64, _: f64) -> f64 {
        super::huang::yaw_rate_eq7(self, v, steer)
    }
}

impl RollModel for super::astrom::AstromParameters {
    fn roll_accel(&self, v: f64, roll: f64, _: f64, steer: f64, steer_rate: f64, _: f64) -> f64 {
        super::astrom::roll_accel(self, v, roll, steer, steer_rate)
    }
    fn yaw_rate(&self, v: f64, steer: f64, _: f64) -> f64 {
        v * steer / self.b
    }
}

/// Where the steer comes from.
pub enum SteerDriver<'a> {
    /// A steer history (angle, rate, acceleration at any time).
    History(&'a dyn SteerSignal),
    /// The rider's PD law on the model's own roll, with the initial steer and steer rate.
    Rider(&'a Rider, f64, f64),
}

/// Run `model` at constant `speed` from `roll0`, `roll_rate0` on the grid `k dt`, `k = 0..n`.
pub fn simulate(
    model: &dyn RollModel,
    speed: f64,
    roll0: f64,
    roll_rate0: f64,
    driver: &SteerDriver<'_>,
    dt: f64,
    n: usize,
) -> Trajectory {
    let v = speed;
    // State: [roll, roll_rate, steer, steer_rate, yaw, x, y]; steer states are used by the
    // rider only (a history is read directly).
    let steer_of = |t: f64, s: &[f64; 7]| -> (f64, f64, f64) {
        match driver {
            SteerDriver::History(sig) => {
                let k = sig.sample(t);
                (k.angle, k.rate, k.accel)
            }
            SteerDriver::Rider(r, _, _) => {
                let cmd = r.command(t, s[0], s[1]);
                (s[2], s[3], r.steer_accel(cmd, s[2], s[3]))
            }
        }
    };
    let f = |t: f64, s: &[f64; 7]| -> [f64; 7] {
        let (d, dd, ddd) = steer_of(t, s);
        let yaw = s[4];
        [
            s[1],
            model.roll_accel(v, s[0], s[1], d, dd, ddd),
            dd,
            ddd,
            model.yaw_rate(v, d, dd),
            v * yaw.cos(),
            -v * yaw.sin(),
        ]
    };
    let (d0, dd0) = match driver {
        SteerDriver::History(sig) => {
            let k = sig.sample(0.0);
            (k.angle, k.rate)
        }
        SteerDriver::Rider(_, d0, dd0) => (*d0, *dd0),
    };
    let states = integrate(f, [roll0, roll_rate0, d0, dd0, 0.0, 0.0, 0.0], dt, n);
    let mut tr = Trajectory::with_capacity(states.len());
    for (k, s) in states.iter().enumerate() {
        let t = k as f64 * dt;
        let (d, dd, _) = steer_of(t, s);
        tr.push(
            t,
            s[0],
            s[1],
            d,
            dd,
            s[4],
            model.yaw_rate(v, d, dd),
            s[5],
            s[6],
        );
    }
    tr
}
