//! The analytic models, each derived from the one [`Bicycle`](crate::bicycle::Bicycle)
//! description: [`huang`] (the seed paper), [`astrom`] (Astrom, Klein & Lennartsson 2005) and
//! [`whipple`] (Meijaard et al. 2007 linearised benchmark). All use [`integrate`].
//!
//! Every model's public inputs and outputs use the benchmark's sign convention: roll positive =
//! lean right, steer positive = steer right, yaw positive = heading turns right.

pub mod integrate;
pub mod whipple;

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
