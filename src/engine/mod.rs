//! The general rigid-body engine: the benchmark bicycle as a rapier3d-f64 multibody rolling on
//! a flat ground through real contact with Coulomb friction.
//!
//! Model (Meijaard et al. 2007 bodies, nothing tuned to agree with any analytic model):
//! - four dynamic bodies, each with its mass, mass centre and full inertia tensor (benchmark
//!   z-down converted to the world's z-up: only `I_xz` changes sign);
//! - a reduced-coordinate multibody (rapier `MultibodyJointSet`): the rear frame with rider is
//!   the free root, a revolute rear axle, a revolute steer joint about the axis tilted back by
//!   lambda that meets the ground at `w + c` (so wheelbase and trail are exactly the
//!   parameters), and a revolute front axle;
//! - each wheel touches a fixed ground through contact, at the exact lowest point of a
//!   knife-edge rim or of a toroidal tyre of crown radius rho (module `contact`: the
//!   narrow phase only detects the pair, a `PhysicsHooks::modify_solver_contacts` hook puts
//!   the solver contact at the exact point).
//!
//! Frames and signs: world x forward, y left, z up (see `crate::bicycle::geometry`); every
//! public angle is in the benchmark convention: roll positive = lean right, steer positive =
//! steer right, yaw positive = heading turned right.
//!
//! Inputs: a steer servo or torque ([`SteerInput`]) and an optional rear-wheel speed servo
//! ([`Drive`]). The torques reported in [`EngineState`] are *measured* from the angular-momentum
//! balance of the driven bodies, not echoed from the inputs.
//!
//! Submodules: `build` (scene and initial state), `contact` (tyre geometry and the contact
//! hook), `measure` (state read-out), `convert` (nalgebra <-> glam).

mod build;
mod contact;
mod convert;
mod measure;

use crate::bicycle::geometry::BicyclePose;
use crate::bicycle::{Bicycle, ParameterError};
use crate::input::{fmt_num, fmt_sig};
use build::{Scene, FRONT_FRAME, FRONT_WHEEL, REAR_FRAME, REAR_WHEEL};
use nalgebra::{Point3, Vector3};

/// Scene and solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineSettings {
    /// Time step of one [`Engine::step`], s (default 1e-3): the interval at which the inputs
    /// are set and the state is read. rapier itself steps at `dt / rapier_steps`.
    pub dt: f64,
    /// rapier solver substeps per rapier step (default 1; rapier's `num_solver_iterations`).
    pub substeps: usize,
    /// rapier world steps per engine step, each of `dt / rapier_steps` s (default 16: a
    /// rapier step of 62.5 us at dt = 1 ms).
    ///
    /// The engine's error is first order in rapier's step, and at rapier's step the contact
    /// geometry is recomputed (substeps keep it fixed over the step), so the accuracy comes
    /// from here: measured against the exact nonlinear Whipple model (benchmark bicycle, 0.5
    /// rad/s roll-rate kick, free steer, 10 s, step-tied contact, 1 substep) the roll error at
    /// 3.5-7 m/s is at most 0.9 % with 16, against 8.4 % at 3.5 m/s for one 1 ms step of 4
    /// substeps with rapier's contact. The inputs (steer, drive) are held over the engine
    /// step; the contact stiffness of [`ContactSoftness::StepTied`] is tied to the rapier step.
    pub rapier_steps: usize,
    /// Iterations of rapier's stabilization (relax) pass per substep (rapier's
    /// `num_internal_stabilization_iterations`; rapier's default is 1, bikecheck's 2).
    ///
    /// Measured against the exact nonlinear Whipple model (benchmark bicycle, 5 m/s, 0.5 rad/s
    /// roll-rate kick, free steer, 10 s, 1 ms x 4 substeps): with 1 iteration the roll is
    /// 26 % off (RMS difference over RMS) and the tyres creep sideways at 4.5 mm/s RMS; with 2
    /// the roll is 1.06 % off and the creep 0.7 mm/s, at the same cost; more iterations change
    /// nothing further. One iteration leaves the coupled velocity constraints of both contacts
    /// and the three joints unconverged after each substep, and the residual slip acts like a
    /// tyre with side slip.
    pub stabilization_iterations: usize,
    /// Start the tyres at the soft contact's equilibrium depth with the solver warm
    /// (default true; see the engine's build notes): without it rapier's soft contact sinks
    /// the tyres in over the first steps and loses energy (the stiff step-tied contact of the
    /// default reaches its equilibrium within the first rapier steps either way).
    pub settle_contacts: bool,
    /// Coulomb friction coefficient between tyre and ground (default 1.0).
    pub friction: f64,
    /// Crown radius rho of a toroidal tyre, m (default 0 = knife edge). The wheel radius stays
    /// the hub height of the upright wheel; the tyre cross-section is a circle of radius rho.
    pub tyre_crown_radius: f64,
    /// Compliance of the tyre-ground contact in rapier's soft-constraint solver.
    pub contact: ContactSoftness,
    /// Rear-wheel drive.
    pub drive: Drive,
    /// How [`SteerInput::Angle`] is realised.
    pub steer_servo: SteerServo,
}

/// How a prescribed steer angle is realised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SteerServo {
    /// An implicit spring-damper on the steer joint (rapier joint spring and damping,
    /// backward Euler) of bandwidth [`SERVO_BANDWIDTH`], critically damped on the joint's
    /// apparent inertia, with the target rate fed forward. The servo torque acts on both
    /// bodies, so the rest of the bicycle feels the steering's inertial reaction.
    #[default]
    Implicit,
    /// The steer joint made a rapier *kinematic* coordinate whose velocity is set each step to
    /// reach the target angle exactly at the step's end. rapier removes kinematic coordinates
    /// from the mass matrix, so the inertial coupling of the prescribed steer acceleration on
    /// the other coordinates is lost: kept for comparison only.
    Kinematic,
}

impl EngineSettings {
    /// The quick engine: one rapier step of dt = 1 ms with 4 substeps and rapier's own soft
    /// contact, about 6 times cheaper than the default and 0.2-8 % off the exact model in roll
    /// (8.4 % at 3.5 m/s, 1.07 % at 5 m/s; README, "The engine's own error"). The settings of
    /// bikecheck before the default became [`EngineSettings::default`]'s.
    pub fn fast() -> Self {
        EngineSettings {
            substeps: 4,
            rapier_steps: 1,
            contact: ContactSoftness::RapierDefault,
            ..EngineSettings::default()
        }
    }

    /// One rapier step, s: `dt / rapier_steps`.
    pub fn rapier_dt(&self) -> f64 {
        self.dt / self.rapier_steps as f64
    }
}

impl Default for EngineSettings {
    fn default() -> Self {
        EngineSettings {
            dt: 1e-3,
            substeps: 1,
            rapier_steps: 16,
            stabilization_iterations: 2,
            settle_contacts: true,
            friction: 1.0,
            tyre_crown_radius: 0.0,
            contact: ContactSoftness::STEP_TIED,
            drive: Drive::Free,
            steer_servo: SteerServo::Implicit,
        }
    }
}

/// Compliance of the tyre-ground contact. rapier solves contacts as soft constraints: a
/// spring of natural frequency f and damping ratio zeta, applied per substep through its
/// error-reduction and constraint-force-mixing factors (rapier's `SpringCoefficients`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactSoftness {
    /// rapier's own softness for contacts with the fixed ground (60 Hz, zeta = 10). Its
    /// frequency is fixed in time, so the contact stays compliant as dt -> 0: the engine then
    /// converges to a bicycle on slightly springy, heavily damped ground, not to the rigid
    /// contact of the Whipple model. The benchmark's capsize speed comes out about 0.06 %
    /// high in that limit (`bikecheck stability --contact rapier --dt-study`).
    #[default]
    RapierDefault,
    /// A natural frequency tied to the step, f = dt_omega / (2 pi dt), so the per-step
    /// correction factors do not depend on dt and the contact becomes rigid as dt -> 0: the
    /// engine converges to the Whipple model's rolling constraint (errors about halve with
    /// each halving of dt).
    StepTied {
        /// Product of the step and the contact's angular frequency, dimensionless (> 0).
        dt_omega: f64,
        /// Damping ratio, dimensionless (>= 0).
        damping_ratio: f64,
    },
}

impl ContactSoftness {
    /// The step-tied softness chosen for the benchmark bicycle's self-stability from a scan of
    /// `dt_omega` 0.5 to 10 and zeta 0.05 to 1: with `dt_omega` = 3 and zeta = 0.1 both
    /// critical speeds converge cleanly at first order, to within 0.001 % of the theory.
    pub const STEP_TIED: ContactSoftness = ContactSoftness::StepTied {
        dt_omega: 3.0,
        damping_ratio: 0.1,
    };

    /// rapier's spring coefficients for a step of `dt` s: (natural frequency Hz, damping
    /// ratio), or `None` to keep rapier's default.
    pub fn spring(&self, dt: f64) -> Option<(f64, f64)> {
        match *self {
            ContactSoftness::RapierDefault => None,
            ContactSoftness::StepTied {
                dt_omega,
                damping_ratio,
            } => Some((dt_omega / (std::f64::consts::TAU * dt), damping_ratio)),
        }
    }
}

/// Rear-wheel drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Drive {
    /// No drive torque: the rear wheel spins freely.
    #[default]
    Free,
    /// A velocity servo on the rear axle holding the wheel's spin relative to the rear frame
    /// at `omega = v0 / r_R` (v0 = the initial speed): an implicit damper of rate
    /// [`SERVO_BANDWIDTH`] on the axle's inertia plus the whole bicycle's (m_T r_R^2), with
    /// the target fed forward.
    ConstantRearWheelSpeed,
}

/// Initial state, public convention. The bicycle starts rolling without slip: contact
/// material points at rest, wheels spinning accordingly, pitch from the exact holonomic
/// constraint, rear contact at the world origin, heading along +x.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InitialState {
    /// Forward speed of the rear contact point, m/s.
    pub speed: f64,
    /// Roll of the rear frame, rad, positive = lean right.
    pub roll: f64,
    /// Roll rate, rad/s.
    pub roll_rate: f64,
    /// Steer angle, rad, positive = steer right.
    pub steer: f64,
    /// Steer rate, rad/s.
    pub steer_rate: f64,
}

/// Steer input for the coming steps (it persists until changed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SteerInput {
    /// No steer torque: the front assembly turns freely.
    Free,
    /// Prescribed steer angle (rad) and rate (rad/s), public convention, as targets for the end
    /// of the coming step (time() + dt). Realised by a servo, an implicit spring-damper on the
    /// steer joint of bandwidth [`SERVO_BANDWIDTH`] (critically damped on the steer joint's
    /// apparent inertia), with the rate fed forward; its torque is reported.
    Angle {
        /// Target steer angle, rad.
        angle: f64,
        /// Target steer rate, rad/s.
        rate: f64,
    },
    /// Steer torque, N m, public sign (positive turns the handlebar right), applied to the front
    /// frame and reacted on the rear frame.
    Torque(f64),
}

/// Bandwidth of the steer and drive servos, rad/s. Both are implicit (rapier's multibody joint
/// springs and damping are backward Euler, unconditionally stable), so a bandwidth well above
/// 1/substep is allowed: at 4e4 rad/s (10 per 0.25 ms substep) the servo behaves almost like
/// a constraint, tracking a 0.05 rad, 1 Hz steer sine to 0.03 % RMS, while its torque acts on
/// both bodies like a real motor's. It is a property of the servo, not fitted to any model.
pub const SERVO_BANDWIDTH: f64 = 4.0e4;

/// State of the bicycle after a step. Angles public convention; vectors in the world frame
/// (x forward, y left, z up) unless said otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngineState {
    /// Time, s.
    pub time: f64,
    /// Roll of the rear frame, rad, positive = lean right.
    pub roll: f64,
    /// Roll rate, rad/s.
    pub roll_rate: f64,
    /// Steer angle, rad, positive = steer right.
    pub steer: f64,
    /// Steer rate, rad/s.
    pub steer_rate: f64,
    /// Yaw (heading), rad, positive = turned right (clockwise from above).
    pub yaw: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Pitch of the rear frame, rad, positive = nose down.
    pub pitch: f64,
    /// Forward speed of the rear contact point along the heading, m/s.
    pub speed: f64,
    /// Spin rate of the rear wheel relative to the rear frame, about its axle (positive =
    /// rolling forward), rad/s.
    pub rear_wheel_rate: f64,
    /// Spin rate of the front wheel relative to the front frame, rad/s, as `rear_wheel_rate`.
    pub front_wheel_rate: f64,
    /// Rear contact point (lowest point of the rear tyre), m.
    pub rear_contact: [f64; 3],
    /// Front contact point, m.
    pub front_contact: [f64; 3],
    /// Slip velocity of the rear tyre's material point at the contact, m/s:
    /// [lateral (positive to the wheel's right), longitudinal (positive forward)].
    pub rear_slip: [f64; 2],
    /// Slip velocity of the front tyre's material point, m/s, as `rear_slip`.
    pub front_slip: [f64; 2],
    /// Normal force of the ground on the rear tyre over the last step, N.
    pub rear_normal_force: f64,
    /// Normal force on the front tyre, N.
    pub front_normal_force: f64,
    /// Friction force of the ground on the rear tyre over the last step, N:
    /// [lateral (to the wheel's right), longitudinal (forward)].
    pub rear_friction: [f64; 2],
    /// Friction force on the front tyre, N, as `rear_friction`.
    pub front_friction: [f64; 2],
    /// Steer torque applied by the steer input over the last step (its average), N m, public
    /// sign. Measured, not taken from the input: the angular-momentum balance of the front
    /// frame and wheel about the steer axis (Euler's law about a moving point), minus gravity
    /// and the front tyre's ground impulse; the joint reaction has no moment about its axis.
    pub steer_torque: f64,
    /// Drive torque on the rear wheel about its axle over the last step (its average; positive
    /// drives forward), N m, measured like `steer_torque` from the rear wheel's balance.
    pub drive_torque: f64,
    /// Kinetic + gravitational potential energy (zero at z = 0), J.
    pub energy: f64,
    /// Largest joint position error (anchor mismatch of the three joints), m. Reduced
    /// coordinates keep it at rounding level; it is reported as a check.
    pub constraint_error: f64,
    /// Mass centre of the whole bicycle, m.
    pub mass_centre: [f64; 3],
}

/// What can go wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// The bicycle has a parameter the engine cannot simulate (e.g. a zero wheel radius).
    #[error("the engine cannot simulate {field} = {}: {why}", fmt_num(*value))]
    Unsupported {
        /// Parameter key or quantity.
        field: String,
        /// Its value.
        value: f64,
        /// Why.
        why: String,
    },
    /// A setting or input out of range.
    #[error("invalid engine setting {field} = {}: expected {why}", fmt_num(*value))]
    InvalidSetting {
        /// Setting name.
        field: String,
        /// Its value.
        value: f64,
        /// What is allowed.
        why: String,
    },
    /// The parameters fail the bicycle's own validation.
    #[error(transparent)]
    Parameters(#[from] ParameterError),
    /// The simulation diverged: a quantity became non-finite (or rapier quarantined a body,
    /// or a speed exceeded [`DIVERGENCE_SPEED`]).
    #[error("simulation diverged at t = {time} s: {state}")]
    NonFinite {
        /// Time of the step that diverged, s.
        time: f64,
        /// Which quantity went bad with its value, and the likely cause (short: the last
        /// finite state is [`Engine::state`]).
        state: String,
    },
    /// The initial state is already beyond what the engine integrates (a quantity
    /// non-finite, or a body faster than [`DIVERGENCE_SPEED`]): nothing was simulated.
    #[error("the engine cannot start: {state}")]
    InitialState {
        /// Which quantity, its value, and the likely cause.
        state: String,
    },
    /// rapier refused something while building the scene.
    #[error("rapier: {0}")]
    Engine(String),
}

/// A body speed (m/s, or rad/s times 1 m) above which the simulation is declared diverged:
/// no bicycle gets there, and beyond it the numbers only grow until they overflow.
pub const DIVERGENCE_SPEED: f64 = 1.0e6;

/// Refuse a bicycle the engine cannot simulate, naming the field: a wheel without radius,
/// mass or inertia, a massless body ([`EngineError::Unsupported`]), or parameters that fail
/// [`Bicycle::validate`] ([`EngineError::Parameters`]). [`Engine::new`] checks the same.
pub fn check_bicycle(b: &Bicycle) -> Result<(), EngineError> {
    build::check_supported(b)?;
    b.validate().map_err(EngineError::Parameters)
}

/// A quantity that left the range the engine integrates: not finite, or beyond
/// [`DIVERGENCE_SPEED`].
#[derive(Debug, Clone, PartialEq)]
struct OutOfRange {
    /// The quantity, e.g. `rear wheel angular speed`.
    what: String,
    /// Its value (NaN or infinite when it became non-finite).
    value: f64,
    /// Its unit.
    unit: &'static str,
}

impl OutOfRange {
    fn non_finite(what: impl Into<String>, value: f64) -> Self {
        OutOfRange {
            what: what.into(),
            value,
            unit: "",
        }
    }
}

impl std::fmt::Display for OutOfRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.value.is_finite() {
            write!(
                f,
                "{} {} {} is beyond the divergence limit {DIVERGENCE_SPEED:e} {}",
                self.what,
                fmt_sig(self.value),
                self.unit,
                self.unit
            )
        } else {
            write!(f, "{} became non-finite ({})", self.what, self.value)
        }
    }
}

/// The magnitude of `v` without overflow (a plain norm of (1e300, 0, 0) squares to inf).
fn magnitude(v: &Vector3<f64>) -> f64 {
    let m = v.amax();
    if m == 0.0 || !m.is_finite() {
        m
    } else {
        m * (v / m).norm()
    }
}

/// The likely cause of an initial state beyond the engine's range: a wheel spun beyond the
/// limit by `speed / r` (a tiny radius), an initial speed or rate within a factor 10 of the
/// limit, or an implausible parameter.
fn initial_cause(b: &Bicycle, init: &InitialState) -> String {
    let mut causes = Vec::new();
    for (key, r) in [("rR", b.rear_wheel.radius), ("rF", b.front_wheel.radius)] {
        let spin = (init.speed / r).abs();
        if spin > DIVERGENCE_SPEED {
            causes.push(format!(
                "{key} = {} m spins its wheel at speed / {key} = {} rad/s: far too small a wheel",
                fmt_num(r),
                fmt_sig(spin)
            ));
        }
    }
    for (name, v, unit) in [
        ("speed", init.speed, "m/s"),
        ("roll_rate", init.roll_rate, "rad/s"),
        ("steer_rate", init.steer_rate, "rad/s"),
    ] {
        if v.abs() > 0.1 * DIVERGENCE_SPEED {
            causes.push(format!(
                "initial {name} = {} {unit}, far beyond any bicycle's",
                fmt_num(v)
            ));
        }
    }
    if causes.is_empty() {
        causes.extend(parameter_cause(b));
    }
    match causes.is_empty() {
        true => "likely cause: an initial speed or rate far beyond a bicycle's".into(),
        false => format!("likely cause: {}", causes.join("; ")),
    }
}

/// The bicycle's implausible parameters as a likely cause of a divergence, if it has any.
fn parameter_cause(b: &Bicycle) -> Option<String> {
    let found = b.implausible();
    if found.is_empty() {
        return None;
    }
    let list: Vec<String> = found
        .iter()
        .map(|i| {
            let unit = crate::bicycle::parameter_doc(i.key).map_or("", |d| d.0);
            format!("{} = {} {unit}", i.key, fmt_num(i.value))
        })
        .collect();
    Some(format!(
        "{}, outside the range of real bicycles",
        list.join(", ")
    ))
}

/// The benchmark bicycle in rapier.
pub struct Engine {
    scene: Scene,
    settings: EngineSettings,
    steer_input: SteerInput,
    /// Servo gains on the steer joint: stiffness (N m/rad) and damping (N m s/rad).
    steer_gains: (f64, f64),
    /// Drive servo: damping (N m s/rad) and target spin rate (rad/s), when driven.
    drive: Option<(f64, f64)>,
    /// Steps taken (time = steps x dt, without accumulated rounding).
    steps: u64,
    time: f64,
    steer_torque: f64,
    drive_torque: f64,
    /// Ground impulses on the rear and front tyre over the last engine step, N s (world).
    ground_impulse: Option<[Vector3<f64>; 2]>,
    /// The last state that was finite.
    last: EngineState,
    /// Set once the simulation diverged: every further step returns it.
    failed: Option<EngineError>,
    /// The bicycle's implausible parameters, the likely cause of a divergence (see
    /// [`parameter_cause`]).
    parameter_cause: Option<String>,
}

impl Engine {
    /// Build the bicycle `b` with settings `s` in the rolling initial state `init`.
    ///
    /// Errors: [`EngineError::Unsupported`] for a bicycle without wheel radius, mass or
    /// inertia (e.g. the TMS preset); [`EngineError::Parameters`] for invalid parameters;
    /// [`EngineError::InvalidSetting`] for settings out of range; [`EngineError::InitialState`]
    /// for an initial state already beyond the engine's range (a wheel of radius 1e-300 m
    /// spun by the speed, a roll rate of 1e6 rad/s), naming the quantity and the likely cause.
    pub fn new(
        b: &Bicycle,
        s: &EngineSettings,
        init: &InitialState,
    ) -> Result<Engine, EngineError> {
        let mut scene = build::build(b, s, init)?;
        let (inv_inertia, m_total) = {
            let mb = scene
                .world
                .multibody_joints
                .get_multibody_mut(scene.multibody)
                .ok_or_else(|| EngineError::Engine("multibody vanished".into()))?;
            (
                mb.dof_inverse_inertia(&scene.world.bodies),
                b.mass_properties().total_mass,
            )
        };
        let apparent = |dof: usize| 1.0 / inv_inertia[dof];
        let wn = SERVO_BANDWIDTH;
        let i_steer = apparent(scene.dofs.steer);
        // Critically damped second-order servo: k = I wn^2, c = 2 I wn.
        let steer_gains = (i_steer * wn * wn, 2.0 * i_steer * wn);
        let drive = match s.drive {
            Drive::Free => None,
            Drive::ConstantRearWheelSpeed => {
                let r = b.rear_wheel.radius;
                let i_drive = apparent(scene.dofs.rear_spin) + m_total * r * r;
                Some((i_drive * wn, init.speed / r))
            }
        };
        let mut e = Engine {
            scene,
            settings: *s,
            steer_input: SteerInput::Free,
            steer_gains,
            drive,
            steps: 0,
            time: 0.0,
            steer_torque: 0.0,
            drive_torque: 0.0,
            ground_impulse: None,
            last: EngineState::default(),
            failed: None,
            parameter_cause: parameter_cause(b),
        };
        e.last = e.measure().map_err(|bad| EngineError::InitialState {
            state: format!("{bad} in the initial state; {}", initial_cause(b, init)),
        })?;
        Ok(e)
    }

    /// Set the steer input for the coming steps.
    pub fn set_steer(&mut self, input: SteerInput) {
        self.steer_input = input;
    }

    /// Advance one step of `dt` (`rapier_steps` rapier steps, each with its substeps).
    ///
    /// Errors: [`EngineError::NonFinite`] when the state diverges (non-finite inputs
    /// included); the engine then stays stopped and returns the same error.
    pub fn step(&mut self) -> Result<(), EngineError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        let before = measure::body_states(&self.scene).map(|s| {
            (
                measure::steer_balance(&self.scene, &s),
                measure::drive_balance(&self.scene, &s),
            )
        });
        let n = self.settings.rapier_steps;
        let h = self.settings.rapier_dt();
        let mut impulse = [Vector3::zeros(); 2];
        for k in 0..n {
            if let Err(bad) = self.apply_controls((n - k) as f64 * h) {
                return Err(self.fail(bad));
            }
            self.scene.world.step_with_events(&self.scene.hook, &());
            if !self.scene.world.quarantine().is_empty() {
                self.time = (self.steps as f64 + (k + 1) as f64 / n as f64) * self.settings.dt;
                return Err(self.fail("a body's pose or velocity (rapier quarantined it)".into()));
            }
            for (j, i) in impulse.iter_mut().enumerate() {
                *i += measure::ground_force(&self.scene, self.scene.tyres[j], h) * h;
            }
        }
        self.steps += 1;
        self.time = self.steps as f64 * self.settings.dt;
        self.ground_impulse = Some(impulse);
        if let (Some((steer0, drive0)), Some(s)) = (before, measure::body_states(&self.scene)) {
            let dt = self.settings.dt;
            let steer1 = measure::steer_balance(&self.scene, &s);
            let drive1 = measure::drive_balance(&self.scene, &s);
            // The balance gives the torque about the upward axis; public steer torque is
            // positive to the right, about the downward axis.
            self.steer_torque = -measure::motor_torque(&steer0, &steer1, &impulse[1], dt);
            self.drive_torque = measure::motor_torque(&drive0, &drive1, &impulse[0], dt);
        }
        match self.measure() {
            Ok(state) => {
                self.last = state;
                Ok(())
            }
            Err(bad) => Err(self.fail(bad.to_string())),
        }
    }

    /// The state after the last step.
    pub fn state(&self) -> EngineState {
        self.last
    }

    /// World poses of the four bodies, the contacts and the steer axis (wheels with their spin).
    pub fn pose(&self) -> BicyclePose {
        match measure::body_states(&self.scene) {
            Some(s) => measure::bicycle_pose(&self.scene, &s),
            None => BicyclePose {
                rear_frame: Default::default(),
                front_frame: Default::default(),
                rear_wheel: Default::default(),
                front_wheel: Default::default(),
                rear_contact: Point3::origin(),
                front_contact: Point3::origin(),
                steer_axis_ground: Point3::origin(),
                steer_axis: Vector3::z(),
            },
        }
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The settings the engine was built with.
    pub fn settings(&self) -> &EngineSettings {
        &self.settings
    }

    /// Record a divergence and return its error: what went wrong and the likely cause, short
    /// (the last finite state is [`Engine::state`], not printed).
    fn fail(&mut self, what: String) -> EngineError {
        let cause = match (&self.parameter_cause, self.steer_input) {
            (Some(p), _) => p.clone(),
            (None, SteerInput::Torque(t)) if t.abs() > 1e3 => {
                format!("a steer torque input of {} N m", fmt_num(t))
            }
            _ => format!(
                "a step dt = {} s too long for this bicycle and its inputs (a smaller dt may run)",
                fmt_num(self.settings.dt)
            ),
        };
        let e = EngineError::NonFinite {
            time: self.time,
            state: format!("{what}; likely cause: {cause}"),
        };
        self.failed = Some(e.clone());
        e
    }

    /// Steer joint axis, world, pointing up.
    fn steer_axis_world(&self, s: &[measure::BodyState; 4]) -> Vector3<f64> {
        s[REAR_FRAME].pose.rotation * self.scene.model.geo.steer_axis
    }

    /// Write the steer and drive inputs into rapier: joint spring/damping and torque pairs.
    /// `remaining` (s) is the time left to the end of the engine step, over which the
    /// kinematic steer servo reaches its target.
    fn apply_controls(&mut self, remaining: f64) -> Result<(), String> {
        let s = measure::body_states(&self.scene).ok_or("multibody missing")?;
        let e = self.steer_axis_world(&s);
        let axle = s[REAR_FRAME].pose.rotation * Vector3::y();
        let (k, c) = self.steer_gains;
        // Generalised force on the steer joint coordinate (about +e, = -public steer) fed
        // forward, and the spring's rest position (joint coordinate).
        let q_steer = measure::multibody(&self.scene)
            .and_then(|mb| mb.link(self.scene.links[FRONT_FRAME]))
            .map(|l| l.joint.coords()[3])
            .ok_or("steer link missing")?;
        let mut kinematic_rate = None;
        let (steer_k, steer_c, steer_rest, steer_ff) = match self.steer_input {
            SteerInput::Free => (0.0, 0.0, 0.0, 0.0),
            SteerInput::Torque(t) => {
                if !t.is_finite() {
                    return Err(format!("steer torque input {t}"));
                }
                (0.0, 0.0, 0.0, -t)
            }
            SteerInput::Angle { angle, rate } => {
                if !(angle.is_finite() && rate.is_finite()) {
                    return Err(format!("steer angle input {angle}, rate {rate}"));
                }
                if self.settings.steer_servo == SteerServo::Kinematic {
                    kinematic_rate = Some((-angle - q_steer) / remaining);
                    (0.0, 0.0, 0.0, 0.0)
                } else {
                    (k, c, -angle, c * -rate)
                }
            }
        };
        let (drive_c, drive_ff) = match self.drive {
            Some((c, omega)) => (c, c * omega),
            None => (0.0, 0.0),
        };
        let dofs = self.scene.dofs;
        let links = self.scene.links;
        let world = &mut self.scene.world;
        let mb = world
            .multibody_joints
            .get_multibody_mut(self.scene.multibody)
            .ok_or("multibody missing")?;
        {
            let damping = mb.damping_mut();
            damping.fill(0.0);
            damping[dofs.steer] = steer_c;
            damping[dofs.rear_spin] = drive_c;
        }
        if let Some(link) = mb.link_mut(links[FRONT_FRAME]) {
            // Index 3 = the first angular axis of the joint frame: the revolute's axis.
            link.joint.set_spring(3, steer_k, steer_rest);
            link.joint.kinematic = kinematic_rate.is_some();
        }
        if let Some(rate) = kinematic_rate {
            mb.generalized_velocity_mut()[dofs.steer] = rate;
        }
        let b = self.scene.bodies;
        let pairs = [
            (b[FRONT_FRAME], e * steer_ff),
            (b[REAR_FRAME], -e * steer_ff),
            (b[REAR_WHEEL], axle * drive_ff),
        ];
        for h in b {
            if let Some(rb) = world.bodies.get_mut(h) {
                rb.reset_torques(false);
            }
        }
        for (h, t) in pairs {
            if let Some(rb) = world.bodies.get_mut(h) {
                rb.add_torque(convert::vec_to_g(&t), false);
            }
        }
        // The reaction of the drive torque on the rear frame.
        if let Some(rb) = world.bodies.get_mut(b[REAR_FRAME]) {
            rb.add_torque(convert::vec_to_g(&(-axle * drive_ff)), false);
        }
        Ok(())
    }

    /// Read the state; on a non-finite or diverged quantity, say which.
    fn measure(&self) -> Result<EngineState, OutOfRange> {
        let missing = |what: &str| OutOfRange::non_finite(format!("{what} (missing)"), f64::NAN);
        let scene = &self.scene;
        let mb = measure::multibody(scene).ok_or_else(|| missing("multibody"))?;
        if let Some((i, x)) = mb
            .generalized_velocity()
            .iter()
            .enumerate()
            .find(|(_, x)| !x.is_finite())
        {
            return Err(OutOfRange::non_finite(
                format!("generalised velocity {i}"),
                *x,
            ));
        }
        let s = measure::body_states(scene).ok_or_else(|| missing("multibody link"))?;
        let names = ["rear frame", "rear wheel", "front frame", "front wheel"];
        for (i, b) in s.iter().enumerate() {
            let parts = [
                (
                    "position",
                    b.pose
                        .translation
                        .vector
                        .iter()
                        .copied()
                        .collect::<Vec<_>>(),
                ),
                (
                    "orientation",
                    b.pose.rotation.coords.iter().copied().collect(),
                ),
                ("velocity", b.v.iter().copied().collect()),
                ("angular velocity", b.w.iter().copied().collect()),
            ];
            for (part, values) in parts {
                if let Some(x) = values.iter().find(|x| !x.is_finite()) {
                    return Err(OutOfRange::non_finite(format!("{} {part}", names[i]), *x));
                }
            }
            for (what, v, unit) in [("speed", &b.v, "m/s"), ("angular speed", &b.w, "rad/s")] {
                let m = magnitude(v);
                if m > DIVERGENCE_SPEED {
                    return Err(OutOfRange {
                        what: format!("{} {what}", names[i]),
                        value: m,
                        unit,
                    });
                }
            }
        }
        let m = &scene.model;
        let p = measure::bicycle_pose(scene, &s);
        let rates = measure::euler_rates(&p.rear_frame.rotation, &s[REAR_FRAME].w);
        let hub_r = Point3::from(p.rear_frame.translation.vector);
        let v_hub = s[REAR_FRAME].velocity_at(&hub_r);
        let speed =
            measure::rear_contact_speed(&v_hub, &rates, m.tyres[0].radius - m.tyres[0].crown);
        let q_steer = mb
            .link(scene.links[FRONT_FRAME])
            .map(|l| l.joint.coords()[3]);
        let q_steer = q_steer.ok_or_else(|| missing("steer link"))?;
        let qd = mb.generalized_velocity();
        let tyre_info = |k: usize, wheel: usize, contact: &Point3<f64>| {
            let axle = s[wheel].pose.rotation * Vector3::y();
            let (right, fwd) = measure::wheel_ground_axes(&axle);
            let slip = s[wheel].velocity_at(contact);
            // The mean force over the engine step (the impulses of its rapier steps over dt);
            // before the first step, that of the settling's last rapier step.
            let f = match self.ground_impulse {
                Some(i) => i[k] / self.settings.dt,
                None => measure::ground_force(scene, scene.tyres[k], self.settings.rapier_dt()),
            };
            (
                [slip.dot(&right), slip.dot(&fwd)],
                f.z,
                [f.dot(&right), f.dot(&fwd)],
            )
        };
        let (rear_slip, rear_n, rear_fr) = tyre_info(0, REAR_WHEEL, &p.rear_contact);
        let (front_slip, front_n, front_fr) = tyre_info(1, FRONT_WHEEL, &p.front_contact);
        let mut energy = 0.0;
        let mut mass = 0.0;
        let mut com = Vector3::zeros();
        for (i, b) in s.iter().enumerate() {
            let mi = &m.inertia[i];
            let r = b.pose.rotation.to_rotation_matrix();
            let i_world = r.matrix() * mi.inertia * r.matrix().transpose();
            energy += 0.5 * mi.mass * b.v.norm_squared()
                + 0.5 * b.w.dot(&(i_world * b.w))
                + mi.mass * m.gravity * b.com.z;
            mass += mi.mass;
            com += b.com.coords * mi.mass;
        }
        com /= mass;
        let state = EngineState {
            time: self.time,
            roll: rates.roll,
            roll_rate: rates.roll_rate,
            steer: -q_steer,
            steer_rate: match self.steer_input {
                // Under the implicit servo rapier's stored generalised velocity of the steer
                // joint is not the rate its angle moves at (measured: about 1/65 of it for the
                // huang bicycle at 1 ms), so the servoed steer rate is the angle's change over
                // the step, which is what the bicycle did.
                SteerInput::Angle { .. } if self.steps > 0 => {
                    (-q_steer - self.last.steer) / self.settings.dt
                }
                _ => -qd[scene.dofs.steer],
            },
            // The heading from the rotation is in (-pi, pi]: unwrap it against the previous
            // step's so that a bicycle riding in circles has a continuous yaw, as the models do.
            yaw: {
                let tau = std::f64::consts::TAU;
                let prev = if self.steps > 0 { self.last.yaw } else { 0.0 };
                rates.yaw + tau * ((prev - rates.yaw) / tau).round()
            },
            yaw_rate: rates.yaw_rate,
            pitch: rates.pitch,
            speed,
            rear_wheel_rate: qd[scene.dofs.rear_spin],
            front_wheel_rate: qd[scene.dofs.front_spin],
            rear_contact: p.rear_contact.coords.into(),
            front_contact: p.front_contact.coords.into(),
            rear_slip,
            front_slip,
            rear_normal_force: rear_n,
            front_normal_force: front_n,
            rear_friction: rear_fr,
            front_friction: front_fr,
            steer_torque: self.steer_torque,
            drive_torque: self.drive_torque,
            energy,
            constraint_error: joint_error(scene, &s),
            mass_centre: com.into(),
        };
        let fields = state_fields(&state);
        if let Some((name, v)) = fields.iter().find(|(_, v)| !v.is_finite()) {
            return Err(OutOfRange::non_finite(*name, *v));
        }
        Ok(state)
    }
}

/// Largest anchor mismatch of the three joints, m: each joint's anchor seen from both bodies,
/// plus the steer axis direction mismatch times the wheelbase.
fn joint_error(scene: &Scene, s: &[measure::BodyState; 4]) -> f64 {
    let geo = &scene.model.geo;
    let rear = measure::rear_frame_hub_pose(scene, &s[REAR_FRAME].pose);
    let rear_axle = (rear.translation.vector - s[REAR_WHEEL].pose.translation.vector).norm();
    let front_axle =
        (s[FRONT_FRAME].pose.translation.vector - s[FRONT_WHEEL].pose.translation.vector).norm();
    let a_rear = rear * Point3::from(geo.steer_axis_point);
    let a_front = s[FRONT_FRAME].pose * Point3::from(geo.steer_axis_point - geo.front_hub);
    let axis_rear = rear.rotation * geo.steer_axis;
    let axis_front = s[FRONT_FRAME].pose.rotation * geo.steer_axis;
    let steer = (a_rear - a_front).norm() + (axis_rear - axis_front).norm() * geo.front_hub.norm();
    let axles = |a: &measure::BodyState, b: &measure::BodyState| {
        ((a.pose.rotation * Vector3::y()) - (b.pose.rotation * Vector3::y())).norm()
    };
    let axle_dirs = (axles(&s[REAR_FRAME], &s[REAR_WHEEL]) * geo.rear_radius)
        .max(axles(&s[FRONT_FRAME], &s[FRONT_WHEEL]) * geo.front_radius);
    rear_axle.max(front_axle).max(steer).max(axle_dirs)
}

/// Every scalar of a state with its name, for finiteness checks and messages.
pub fn state_fields(s: &EngineState) -> [(&'static str, f64); 30] {
    [
        ("roll", s.roll),
        ("roll_rate", s.roll_rate),
        ("steer", s.steer),
        ("steer_rate", s.steer_rate),
        ("yaw", s.yaw),
        ("yaw_rate", s.yaw_rate),
        ("pitch", s.pitch),
        ("speed", s.speed),
        ("rear_wheel_rate", s.rear_wheel_rate),
        ("front_wheel_rate", s.front_wheel_rate),
        ("rear_contact.x", s.rear_contact[0]),
        ("rear_contact.y", s.rear_contact[1]),
        ("rear_contact.z", s.rear_contact[2]),
        ("front_contact.x", s.front_contact[0]),
        ("front_contact.y", s.front_contact[1]),
        ("front_contact.z", s.front_contact[2]),
        ("rear_slip.lateral", s.rear_slip[0]),
        ("rear_slip.longitudinal", s.rear_slip[1]),
        ("front_slip.lateral", s.front_slip[0]),
        ("front_slip.longitudinal", s.front_slip[1]),
        ("rear_normal_force", s.rear_normal_force),
        ("front_normal_force", s.front_normal_force),
        ("rear_friction.lateral", s.rear_friction[0]),
        ("rear_friction.longitudinal", s.rear_friction[1]),
        ("front_friction.lateral", s.front_friction[0]),
        ("front_friction.longitudinal", s.front_friction[1]),
        ("steer_torque", s.steer_torque),
        ("drive_torque", s.drive_torque),
        ("energy", s.energy),
        ("constraint_error", s.constraint_error),
    ]
}
