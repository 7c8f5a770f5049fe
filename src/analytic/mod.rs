//! The analytic models, each derived from the one [`Bicycle`](crate::bicycle::Bicycle)
//! description: [`huang`] (the seed paper), [`astrom`] (Astrom, Klein & Lennartsson 2005) and
//! [`whipple`] (Meijaard et al. 2007 linearised benchmark), all integrated by [`integrate`], and
//! [`whipple_nonlinear`] (the same benchmark bicycle without linearisation, the exact reference,
//! integrated adaptively to 1e-10).
//!
//! Every model's public inputs and outputs use the benchmark's sign convention: roll positive =
//! lean right, steer positive = steer right, yaw positive = heading turns right.

pub mod integrate;
pub mod whipple;
pub mod whipple_nonlinear;

/// A steer angle history given to a model as input: angle, rate and acceleration at a time.
pub trait SteerSignal: Send + Sync {
    /// Steer angle (rad, positive right), rate (rad/s) and acceleration (rad/s^2) at `t` (s).
    fn sample(&self, t: f64) -> SteerSample;
}

/// One sample of a [`SteerSignal`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SteerSample {
    /// Steer angle, rad, positive = steer right.
    pub angle: f64,
    /// Steer rate, rad/s.
    pub rate: f64,
    /// Steer acceleration, rad/s^2.
    pub accel: f64,
}

impl<F: Fn(f64) -> SteerSample + Send + Sync> SteerSignal for F {
    fn sample(&self, t: f64) -> SteerSample {
        self(t)
    }
}

pub mod astrom;
pub mod huang;
pub mod roll_model;

/// Why a model cannot be built for a bicycle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{model} model cannot use bicycle '{bicycle}': {why}")]
pub struct ModelError {
    /// Model name.
    pub model: &'static str,
    /// Bicycle name.
    pub bicycle: String,
    /// What is wrong.
    pub why: String,
}

/// Time series of a model run on a fixed grid, public convention, SI units.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Trajectory {
    /// Sample times, s.
    pub time: Vec<f64>,
    /// Roll, rad (positive = lean right).
    pub roll: Vec<f64>,
    /// Roll rate, rad/s.
    pub roll_rate: Vec<f64>,
    /// Steer, rad (positive = steer right).
    pub steer: Vec<f64>,
    /// Steer rate, rad/s.
    pub steer_rate: Vec<f64>,
    /// Yaw, rad (positive = heading turned right).
    pub yaw: Vec<f64>,
    /// Yaw rate, rad/s.
    pub yaw_rate: Vec<f64>,
    /// Rear contact, world x (forward), m.
    pub x: Vec<f64>,
    /// Rear contact, world y (left), m.
    pub y: Vec<f64>,
    /// Steer torque the model needs to follow its steer, N m (Whipple with prescribed steer
    /// only; empty otherwise).
    pub steer_torque: Vec<f64>,
}

impl Trajectory {
    /// An empty trajectory with room for `n` samples.
    pub fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        Trajectory {
            time: v(),
            roll: v(),
            roll_rate: v(),
            steer: v(),
            steer_rate: v(),
            yaw: v(),
            yaw_rate: v(),
            x: v(),
            y: v(),
            steer_torque: Vec::new(),
        }
    }

    /// An empty trajectory with room for `n` samples, steer torque included.
    pub fn with_torque_capacity(n: usize) -> Self {
        Trajectory {
            steer_torque: Vec::with_capacity(n),
            ..Self::with_capacity(n)
        }
    }

    /// Append one sample.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        t: f64,
        roll: f64,
        roll_rate: f64,
        steer: f64,
        steer_rate: f64,
        yaw: f64,
        yaw_rate: f64,
        x: f64,
        y: f64,
    ) {
        self.time.push(t);
        self.roll.push(roll);
        self.roll_rate.push(roll_rate);
        self.steer.push(steer);
        self.steer_rate.push(steer_rate);
        self.yaw.push(yaw);
        self.yaw_rate.push(yaw_rate);
        self.x.push(x);
        self.y.push(y);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}
