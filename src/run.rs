//! `bikecheck run`: the engine and every selected analytic model on one time grid, from one
//! scene. Data flows one way: scene -> bicycle -> models and engine -> time series ->
//! comparison ([`crate::compare`]) -> report ([`crate::report`]) and trace
//! ([`crate::trace`], recorded by `record`).

use crate::analytic::astrom::{self, AstromParameters};
use crate::analytic::huang::{self, HuangParameters, InertiaReading, ModelInitial, SteerLaw};
use crate::analytic::roll_model::{self, SteerDriver};
use crate::analytic::whipple::WhippleModel;
use crate::analytic::{SteerSample, SteerSignal, Trajectory};
use crate::bicycle::geometry::BicyclePose;
use crate::bicycle::Bicycle;
use crate::compare::{self, Residual, StateMetrics};
use crate::control::{self, FilterState, PdGains, Rider};
use crate::engine::{self, Engine, EngineSettings, EngineState, SteerInput};
use crate::scene::{DriveMode, DriveSpec, LoadedScene, SteerSpec};
use crate::signal::TimeSignal;
use std::collections::BTreeMap;

/// A roll beyond which the engine bicycle is said to have fallen and the run stops, rad.
pub const FALL_ROLL: f64 = 1.0;

/// Command-line overrides of the scene.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions {
    /// Duration override, s.
    pub duration: Option<f64>,
    /// Step override, s.
    pub dt: Option<f64>,
    /// Run the analytic models only (no engine; closed-loop drive).
    pub analytic_only: bool,
    /// Show a progress bar on a terminal.
    pub progress: bool,
}

/// The engine's run, every step.
#[derive(Debug, Clone, Default)]
pub struct EngineRun {
    /// State after each step, the first at t = 0.
    pub states: Vec<EngineState>,
    /// Steer the scene asked for at each sample (NaN for free steer or torque), rad.
    pub steer_command: Vec<f64>,
    /// Body poses at each logged sample.
    pub poses: Vec<BicyclePose>,
    /// Times of `poses`, s.
    pub pose_times: Vec<f64>,
    /// Time the bicycle fell (|roll| > [`FALL_ROLL`]), s.
    pub fell_at: Option<f64>,
    /// Why the engine stopped early, if it failed.
    pub error: Option<String>,
}

/// One analytic model's run and its comparison with the engine.
#[derive(Debug, Clone)]
pub struct ModelRun {
    /// Model name (`huang`, `huang_as_published`, `astrom`, `whipple`).
    pub name: String,
    /// How it was driven.
    pub drive: DriveMode,
    /// What drove it, in words.
    pub note: String,
    /// Its time series.
    pub trajectory: Trajectory,
    /// Metrics per state against the engine (empty without an engine).
    pub metrics: BTreeMap<String, StateMetrics>,
}

/// The residual audit of Huang's equations along the engine trajectory.
#[derive(Debug, Clone)]
pub struct ResidualAudit {
    /// Eq (17), roll balance.
    pub eq17: Residual,
    /// Eq (18), pitch balance, with the scene's coefficient reading.
    pub eq18: Residual,
    /// Eq (18) plus the moment `b N_F` of the engine's front normal force about the rear
    /// contact, which the paper left out.
    pub eq18_with_front_normal: Residual,
    /// Eq (19), yaw balance.
    pub eq19: Residual,
}

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// The scene.
    pub scene: LoadedScene,
    /// The bicycle (overrides applied).
    pub bicycle: Bicycle,
    /// Step, s.
    pub dt: f64,
    /// Duration asked for, s.
    pub duration: f64,
    /// The engine run, unless analytic-only.
    pub engine: Option<EngineRun>,
    /// Each model's run.
    pub models: Vec<ModelRun>,
    /// Residual audit (needs the engine).
    pub residuals: Option<ResidualAudit>,
    /// The rider's gains, when the scene has a rider.
    pub rider_gains: Option<PdGains>,
    /// Model reductions and settings, human-readable.
    pub reductions: String,
    /// Events in time order.
    pub events: Vec<crate::trace::Event>,
}

/// A steer history sampled every `dt`, interpolated by cubic Hermite segments through the
/// sampled angles and rates (so angle, rate and acceleration are consistent).
pub struct SampledSteer {
    dt: f64,
    angle: Vec<f64>,
    rate: Vec<f64>,
}

impl SampledSteer {
    /// From samples at `k dt`.
    pub fn new(dt: f64, angle: Vec<f64>, rate: Vec<f64>) -> Self {
        SampledSteer { dt, angle, rate }
    }
}

impl SteerSignal for SampledSteer {
    fn sample(&self, t: f64) -> SteerSample {
        let n = self.angle.len();
        if n == 0 {
            return SteerSample::default();
        }
        let u = (t / self.dt).max(0.0);
        let k = (u.floor() as usize).min(n.saturating_sub(2));
        if n == 1 {
            return SteerSample {
                angle: self.angle[0],
                rate: self.rate[0],
                accel: 0.0,
            };
        }
        let s = (u - k as f64).clamp(0.0, 1.0);
        let h = self.dt;
        let (p0, p1, m0, m1) = (
            self.angle[k],
            self.angle[k + 1],
            self.rate[k] * h,
            self.rate[k + 1] * h,
        );
        let (s2, s3) = (s * s, s * s * s);
        let angle = (2.0 * s3 - 3.0 * s2 + 1.0) * p0
            + (s3 - 2.0 * s2 + s) * m0
            + (-2.0 * s3 + 3.0 * s2) * p1
            + (s3 - s2) * m1;
        let d1 = (6.0 * s2 - 6.0 * s) * p0
            + (3.0 * s2 - 4.0 * s + 1.0) * m0
            + (-6.0 * s2 + 6.0 * s) * p1
            + (3.0 * s2 - 2.0 * s) * m1;
        let d2 = (12.0 * s - 6.0) * p0
            + (6.0 * s - 4.0) * m0
            + (-12.0 * s + 6.0) * p1
            + (6.0 * s - 2.0) * m1;
        SteerSample {
            angle,
            rate: d1 / h,
            accel: d2 / (h * h),
        }
    }
}

struct SignalSteer(TimeSignal);

impl SteerSignal for SignalSteer {
    fn sample(&self, t: f64) -> SteerSample {
        let [angle, rate, accel] = self.0.eval(t);
        SteerSample { angle, rate, accel }
    }
}

/// The rider of a controller scene, gains designed where asked.
fn rider_of(scene: &LoadedScene, bicycle: &Bicycle) -> anyhow::Result<Option<Rider>> {
    let SteerSpec::Controller(c) = &scene.scene.steer else {
        return Ok(None);
    };
    let v = scene.scene.initial.speed;
    let gains = match (&c.kp, &c.kd, &c.design) {
        (Some(kp), Some(kd), _) => PdGains { kp: *kp, kd: *kd },
        (_, _, Some(d)) => {
            let (wn, z) = (d.natural_frequency, d.damping);
            if d.model == "astrom" {
                control::design_on_astrom(&AstromParameters::from_bicycle(bicycle)?, v, wn, z)?
            } else {
                let reading = scene.scene.models.huang_inertia;
                control::design_on_huang(
                    &HuangParameters::from_bicycle(bicycle, reading)?,
                    v,
                    wn,
                    z,
                )?
            }
        }
        _ => anyhow::bail!(
            "{}: steer controller needs kp and kd or a design",
            scene.origin
        ),
    };
    let roll_setpoint = match &c.roll_setpoint {
        Some(s) => Some(TimeSignal::new(s, &scene.base_dir).map_err(anyhow::Error::msg)?),
        None => None,
    };
    Ok(Some(Rider {
        gains,
        filter_frequency: c.filter_frequency,
        filter_damping: c.filter_damping,
        roll_setpoint,
    }))
}

fn signal_of(scene: &LoadedScene) -> anyhow::Result<Option<TimeSignal>> {
    match &scene.scene.steer {
        SteerSpec::Prescribed { signal } | SteerSpec::Torque { signal } => Ok(Some(
            TimeSignal::new(signal, &scene.base_dir).map_err(anyhow::Error::msg)?,
        )),
        _ => Ok(None),
    }
}

/// Run the engine for `n` samples (n - 1 steps), driving the steer as the scene says.
#[allow(clippy::too_many_arguments)]
fn run_engine(
    scene: &LoadedScene,
    bicycle: &Bicycle,
    dt: f64,
    n: usize,
    rider: Option<&Rider>,
    signal: Option<&TimeSignal>,
    log_stride: usize,
    progress: bool,
) -> Result<EngineRun, engine::EngineError> {
    let sc = &scene.scene;
    let settings = EngineSettings {
        dt,
        substeps: sc.engine.substeps,
        friction: sc.engine.friction,
        tyre_crown_radius: sc.engine.tyre_crown_radius,
        contact: sc.engine.contact.softness(),
        drive: match sc.drive {
            DriveSpec::Free => engine::Drive::Free,
            DriveSpec::ConstantRearWheelSpeed => engine::Drive::ConstantRearWheelSpeed,
        },
        ..EngineSettings::default()
    };
    let i = &sc.initial;
    let init = engine::InitialState {
        speed: i.speed,
        roll: i.roll,
        roll_rate: i.roll_rate,
        steer: i.steer,
        steer_rate: i.steer_rate,
    };
    let mut eng = Engine::new(bicycle, &settings, &init)?;
    let mut out = EngineRun::default();
    let mut filter = FilterState {
        steer: i.steer,
        steer_rate: i.steer_rate,
    };
    let bar = progress_bar(progress, n as u64, "engine");
    for k in 0..n {
        let t = k as f64 * dt;
        let st = eng.state();
        let command = match (&sc.steer, rider, signal) {
            (SteerSpec::Prescribed { .. }, _, Some(s)) => s.eval(t)[0],
            (SteerSpec::Controller(_), Some(_), _) => filter.steer,
            _ => f64::NAN,
        };
        out.states.push(st);
        out.steer_command.push(command);
        if k % log_stride == 0 {
            out.poses.push(eng.pose());
            out.pose_times.push(t);
        }
        if st.roll.abs() > FALL_ROLL {
            out.fell_at = Some(t);
            break;
        }
        if k + 1 == n {
            break;
        }
        let input = match (&sc.steer, rider, signal) {
            (SteerSpec::Free, _, _) => SteerInput::Free,
            (SteerSpec::Prescribed { .. }, _, Some(s)) => {
                let [a, r, _] = s.eval(t + dt);
                SteerInput::Angle { angle: a, rate: r }
            }
            (SteerSpec::Torque { .. }, _, Some(s)) => SteerInput::Torque(s.eval(t)[0]),
            (SteerSpec::Controller(_), Some(r), _) => {
                let cmd = r.command(t, st.roll, st.roll_rate);
                filter.advance(r, cmd, dt);
                SteerInput::Angle {
                    angle: filter.steer,
                    rate: filter.steer_rate,
                }
            }
            _ => SteerInput::Free,
        };
        eng.set_steer(input);
        if let Err(e) = eng.step() {
            out.error = Some(e.to_string());
            break;
        }
        if let Some(b) = &bar {
            if k % 256 == 0 {
                b.set_position(k as u64);
            }
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(out)
}

/// A progress bar on a terminal (none otherwise, or when not asked).
pub fn progress_bar(enabled: bool, len: u64, what: &str) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !enabled || !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(len);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:>8} [{bar:40}] {pos}/{len} steps {per_sec} eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    b.set_message(what.to_string());
    Some(b)
}

/// The roll row of the linear Whipple model with the steer as input (steer torque free to be
/// whatever the steer needs).
struct WhippleRollRow<'a>(&'a WhippleModel);

impl roll_model::RollModel for WhippleRollRow<'_> {
    fn roll_accel(
        &self,
        v: f64,
        roll: f64,
        roll_rate: f64,
        steer: f64,
        steer_rate: f64,
        steer_accel: f64,
    ) -> f64 {
        let w = self.0;
        let rest = w.generalised_forces(
            v,
            [roll, steer],
            [roll_rate, steer_rate],
            [0.0, steer_accel],
        )[0];
        -rest / w.m[0][0]
    }
    fn yaw_rate(&self, v: f64, steer: f64, steer_rate: f64) -> f64 {
        self.0.yaw_rate(v, steer, steer_rate)
    }
}

/// A model run fed a steer signal from its t = 0: (signal, roll0 rad, roll rate0 rad/s,
/// samples) -> trajectory.
type ReplayRun<'a> = dyn Fn(&dyn SteerSignal, f64, f64, usize) -> anyhow::Result<Trajectory> + 'a;

/// A steer signal seen from `t0`: `sample(t)` is the inner signal at `t0 + t`.
struct Shifted<'a> {
    inner: &'a dyn SteerSignal,
    t0: f64,
}

impl SteerSignal for Shifted<'_> {
    fn sample(&self, t: f64) -> SteerSample {
        self.inner.sample(self.t0 + t)
    }
}

/// Predictions restarted from the engine every `every` samples, stitched into one trajectory
/// of `n` samples at step `dt`: segment k starts at sample k * every from the engine's roll,
/// roll rate, heading and rear-contact position there, runs `segment(t0, anchor, len)` (a
/// model run from t = 0 with `len` samples, its heading and position starting at 0), and is
/// placed in the world by the engine's heading and position at t0. The error then measures
/// how well the model predicts over one horizon, not how an open-loop unstable roll mode
/// amplifies a tiny mismatch over the whole run.
pub fn stitch_restarts(
    n: usize,
    every: usize,
    dt: f64,
    anchors: &[EngineState],
    segment: &dyn Fn(f64, &EngineState, usize) -> anyhow::Result<Trajectory>,
) -> anyhow::Result<Trajectory> {
    let every = every.max(1);
    let mut out = Trajectory::with_capacity(n);
    let mut torque = Vec::new();
    let mut start = 0;
    while start < n {
        let len = every.min(n - start);
        let a = anchors.get(start).ok_or_else(|| {
            anyhow::anyhow!(
                "no engine state at sample {start} to restart from ({} states)",
                anchors.len()
            )
        })?;
        let t0 = start as f64 * dt;
        let seg = segment(t0, a, len)?;
        // A model run that stops early (a non-finite state) ends the trajectory there, as a
        // single prediction would.
        let full = len;
        let len = len.min(seg.len());
        // Model frame: heading 0 along +x, y to the left; world: the engine's at t0.
        let (sin, cos) = a.yaw.sin_cos();
        let (x0, y0) = (a.rear_contact[0], a.rear_contact[1]);
        for k in 0..len {
            let (xs, ys) = (seg.x[k], seg.y[k]);
            out.push(
                t0 + seg.time[k],
                seg.roll[k],
                seg.roll_rate[k],
                seg.steer[k],
                seg.steer_rate[k],
                a.yaw + seg.yaw[k],
                seg.yaw_rate[k],
                x0 + cos * xs + sin * ys,
                y0 - sin * xs + cos * ys,
            );
        }
        torque.extend(seg.steer_torque.iter().take(len));
        if len < full {
            break;
        }
        start += len;
    }
    if torque.len() == out.len() {
        out.steer_torque = torque;
    }
    Ok(out)
}

/// What a model run needs from the scene, shared by every model.
struct ModelContext<'a> {
    scene: &'a LoadedScene,
    dt: f64,
    n: usize,
    /// The engine's measured steer, when the drive is replay.
    history: Option<&'a dyn SteerSignal>,
    /// With replay and a `replay_horizon`: the engine's states (one per sample) and the
    /// number of samples between restarts.
    restarts: Option<(&'a [EngineState], usize)>,
    rider: Option<&'a Rider>,
    /// The scene's prescribed steer signal (prescribed scenes only).
    prescribed: Option<SignalSteer>,
}

/// A model's run: the drive used, what drove it, and its trajectory.
type Driven = (DriveMode, String, Trajectory);

impl ModelContext<'_> {
    fn initial(&self) -> &crate::scene::InitialSpec {
        &self.scene.scene.initial
    }

    /// A steer-input roll model on a steer history.
    fn on_history(&self, m: &dyn roll_model::RollModel, h: &dyn SteerSignal) -> Trajectory {
        let i = self.initial();
        roll_model::simulate(
            m,
            i.speed,
            i.roll,
            i.roll_rate,
            &SteerDriver::History(h),
            self.dt,
            self.n,
        )
    }

    /// A model fed the engine's measured steer `h`: one prediction over the whole run, or,
    /// with a replay horizon, predictions restarted from the engine's state every horizon
    /// ([`stitch_restarts`]). `run(signal, roll0, roll_rate0, samples)` runs the model from
    /// t = 0 of `signal`.
    fn replayed(&self, h: &dyn SteerSignal, run: &ReplayRun<'_>) -> anyhow::Result<Trajectory> {
        let i = self.initial();
        match self.restarts {
            None => run(h, i.roll, i.roll_rate, self.n),
            Some((states, every)) => {
                stitch_restarts(self.n, every, self.dt, states, &|t0, a, len| {
                    run(&Shifted { inner: h, t0 }, a.roll, a.roll_rate, len)
                })
            }
        }
    }

    /// The replay note: what the model was fed, and how often it was restarted.
    fn replay_note(&self, what: &str) -> String {
        match self.restarts {
            None => format!("{what} fed the engine's measured steer"),
            Some((_, every)) => format!(
                "{what} fed the engine's measured steer, restarted from the engine's roll, roll \
                 rate, heading and position every {} s",
                crate::report::fmt_g(every as f64 * self.dt)
            ),
        }
    }

    /// Replay of the engine's steer or the scene's rider on the model's own roll, whichever
    /// applies; `None` when the scene has neither (the model then needs its own steer law).
    fn replay_or_rider(
        &self,
        m: &dyn roll_model::RollModel,
        what: &str,
    ) -> Option<anyhow::Result<Driven>> {
        let i = self.initial();
        if let Some(h) = self.history {
            let v = i.speed;
            let tr = self.replayed(h, &|sig, roll0, rate0, len| {
                Ok(roll_model::simulate(
                    m,
                    v,
                    roll0,
                    rate0,
                    &SteerDriver::History(sig),
                    self.dt,
                    len,
                ))
            });
            return Some(tr.map(|tr| (DriveMode::Replay, self.replay_note(what), tr)));
        }
        let r = self
            .rider
            .filter(|_| matches!(self.scene.scene.steer, SteerSpec::Controller(_)))?;
        let driver = SteerDriver::Rider(r, i.steer, i.steer_rate);
        let tr = roll_model::simulate(m, i.speed, i.roll, i.roll_rate, &driver, self.dt, self.n);
        Some(Ok((
            DriveMode::ClosedLoop,
            format!("{what} with the scene's rider on its own roll"),
            tr,
        )))
    }

    /// The steer held at its initial value (for models without a steer law of their own).
    fn held_steer(&self) -> impl Fn(f64) -> SteerSample + Send + Sync {
        let steer0 = self.initial().steer;
        move |_t: f64| SteerSample {
            angle: steer0,
            rate: 0.0,
            accel: 0.0,
        }
    }
}

fn run_huang(
    c: &ModelContext<'_>,
    bicycle: &Bicycle,
    reading: InertiaReading,
) -> anyhow::Result<Driven> {
    let p = HuangParameters::from_bicycle(bicycle, reading)?
        .with_eq19_inertia(c.scene.scene.models.huang_eq19);
    if let Some(d) = c.replay_or_rider(&p, "eq 17") {
        return d;
    }
    if let Some(s) = &c.prescribed {
        return Ok((
            DriveMode::ClosedLoop,
            "eq 17 fed the prescribed steer".into(),
            c.on_history(&p, s),
        ));
    }
    let i = c.initial();
    let init = ModelInitial {
        speed: i.speed,
        roll: i.roll,
        roll_rate: i.roll_rate,
        steer: i.steer,
    };
    let tr = huang::simulate(&p, &init, SteerLaw::Eq19, &c.held_steer(), c.dt, c.n);
    Ok((
        DriveMode::ClosedLoop,
        "eq 17 with its own free-steer law, eq 19".into(),
        tr,
    ))
}

fn run_astrom(c: &ModelContext<'_>, bicycle: &Bicycle) -> anyhow::Result<Driven> {
    let p = AstromParameters::from_bicycle(bicycle)?;
    if let Some(d) = c.replay_or_rider(&p, "roll model") {
        return d;
    }
    let i = c.initial();
    // Prescribed steps are integrated exactly in Astrom's own momentum form.
    if let Some(s) = &c.prescribed {
        let tr = astrom::simulate(&p, i.speed, i.roll, i.roll_rate, s, c.dt, c.n);
        return Ok((DriveMode::ClosedLoop, "fed the prescribed steer".into(), tr));
    }
    let tr = astrom::simulate(&p, i.speed, i.roll, i.roll_rate, &c.held_steer(), c.dt, c.n);
    Ok((
        DriveMode::ClosedLoop,
        "no steer law of its own: steer held at its initial value".into(),
        tr,
    ))
}

fn run_whipple(
    c: &ModelContext<'_>,
    bicycle: &Bicycle,
    signal: Option<&TimeSignal>,
) -> anyhow::Result<Driven> {
    let w = WhippleModel::from_bicycle(bicycle)?;
    let i = c.initial();
    let (v, dt, n) = (i.speed, c.dt, c.n);
    let x0 = [i.roll, i.steer, i.roll_rate, i.steer_rate];
    match (&c.scene.scene.steer, signal) {
        // The Whipple model predicts its own steer: it always runs closed loop here.
        (SteerSpec::Free, _) => {
            let tr = w.free_response(v, x0, dt, n)?;
            Ok((
                DriveMode::ClosedLoop,
                "free steer (steer torque 0): its own steer".into(),
                tr,
            ))
        }
        (SteerSpec::Torque { .. }, Some(s)) => {
            let s = s.clone();
            let tr = w.torque_response(v, x0, &move |t| [0.0, s.eval(t)[0]], dt, n)?;
            Ok((DriveMode::ClosedLoop, "the scene's steer torque".into(), tr))
        }
        _ => {
            if let Some(h) = c.history {
                let tr = c.replayed(h, &|sig, roll0, rate0, len| {
                    Ok(w.prescribed_steer_response(v, [roll0, rate0], sig, dt, len)?)
                })?;
                return Ok((DriveMode::Replay, c.replay_note("roll row"), tr));
            }
            if let Some(d) = c.replay_or_rider(&WhippleRollRow(&w), "roll row") {
                return d;
            }
            if let Some(s) = &c.prescribed {
                let tr = w.prescribed_steer_response(v, [i.roll, i.roll_rate], s, dt, n)?;
                return Ok((
                    DriveMode::ClosedLoop,
                    "roll row fed the prescribed steer".into(),
                    tr,
                ));
            }
            let tr = w.free_response(v, x0, dt, n)?;
            Ok((DriveMode::ClosedLoop, "free steer".into(), tr))
        }
    }
}

/// Run one analytic model as the scene asks. Returns the drive used, a note and the trajectory.
#[allow(clippy::too_many_arguments)]
fn run_model(
    name: &str,
    scene: &LoadedScene,
    bicycle: &Bicycle,
    dt: f64,
    n: usize,
    drive: DriveMode,
    rider: Option<&Rider>,
    signal: Option<&TimeSignal>,
    engine_steer: Option<&SampledSteer>,
    engine_states: &[EngineState],
) -> anyhow::Result<Driven> {
    let history = engine_steer
        .filter(|_| drive == DriveMode::Replay)
        .map(|s| s as &dyn SteerSignal);
    let restarts = scene
        .scene
        .models
        .replay_horizon
        .filter(|_| history.is_some() && !engine_states.is_empty())
        .map(|h| (engine_states, ((h / dt).round() as usize).max(2)))
        // A horizon as long as the run is a single prediction.
        .filter(|(_, every)| *every < n);
    let prescribed = signal
        .filter(|_| matches!(scene.scene.steer, SteerSpec::Prescribed { .. }))
        .map(|s| SignalSteer(s.clone()));
    let c = ModelContext {
        scene,
        dt,
        n,
        history,
        restarts,
        rider,
        prescribed,
    };
    match name {
        "huang" => run_huang(&c, bicycle, scene.scene.models.huang_inertia),
        "huang_as_published" => run_huang(&c, bicycle, InertiaReading::AsPublished),
        "astrom" => run_astrom(&c, bicycle),
        "whipple" => run_whipple(&c, bicycle, signal),
        other => anyhow::bail!("unknown model '{other}'"),
    }
}

/// The residual audit of Huang's eqs 17-19 along the engine's states.
pub fn residual_audit(
    p: &HuangParameters,
    reading: huang::Eq18Reading,
    states: &[EngineState],
    dt: f64,
) -> ResidualAudit {
    let roll_rate: Vec<f64> = states.iter().map(|s| s.roll_rate).collect();
    let roll_accel = compare::derivative(&roll_rate, dt);
    let e17: Vec<[f64; 3]> = states
        .iter()
        .zip(&roll_accel)
        .map(|(s, a)| huang::eq17_terms(p, s.speed, s.roll, *a, s.steer))
        .collect();
    let e18: Vec<[f64; 2]> = states
        .iter()
        .map(|s| huang::eq18_terms(p, reading, s.speed, s.roll_rate, s.steer))
        .collect();
    let e18n: Vec<[f64; 3]> = states
        .iter()
        .zip(&e18)
        .map(|(s, t)| [t[0], t[1], p.b * s.front_normal_force])
        .collect();
    let e19: Vec<[f64; 2]> = states
        .iter()
        .map(|s| huang::eq19_terms(p, s.speed, s.roll, s.steer, s.steer_rate))
        .collect();
    ResidualAudit {
        eq17: compare::residual(&e17),
        eq18: compare::residual(&e18),
        eq18_with_front_normal: compare::residual(&e18n),
        eq19: compare::residual(&e19),
    }
}

/// Run a scene: the engine (unless analytic-only), the models, the comparison.
///
/// An engine failure (divergence) does not lose the run: the output holds everything up to it
/// and [`EngineRun::error`] says what happened; the caller decides the exit code.
pub fn run(scene: &LoadedScene, opts: &RunOptions) -> anyhow::Result<RunOutput> {
    let sc = &scene.scene;
    let bicycle = scene.bicycle()?;
    let dt = opts.dt.unwrap_or(sc.dt);
    let duration = opts.duration.unwrap_or(sc.duration);
    if !(dt > 0.0 && dt <= 0.02 && dt.is_finite()) {
        anyhow::bail!("--dt {dt}: a step 0 < dt <= 0.02 s is allowed");
    }
    // Every engine state is kept (a few hundred bytes a step): the same limits as scene files.
    if !(duration.is_finite()
        && duration >= 2.0 * dt
        && duration <= 3600.0
        && duration / dt <= 2.0e7)
    {
        anyhow::bail!(
            "--duration {duration}: a duration from two steps ({} s) to 3600 s, of at most 2e7 steps, is allowed",
            2.0 * dt
        );
    }
    if let Some(le) = sc.outputs.log_every.filter(|le| *le < dt || *le > duration) {
        anyhow::bail!("outputs.log_every = {le} s of {}: must lie between dt ({dt} s) and the duration ({duration} s)", scene.origin);
    }
    let n = (duration / dt).round() as usize + 1;
    let log_stride = ((sc.outputs.interval(dt) / dt).round() as usize).max(1);
    let rider = rider_of(scene, &bicycle)?;
    let signal = signal_of(scene)?;
    let mut events = Vec::new();
    let mut reductions = reductions_text(&bicycle, sc.models.huang_inertia)?;
    if let Some(r) = &rider {
        reductions.push_str(&format!(
            "rider: steer_cmd = kp (roll - setpoint) + kd roll_rate, kp = {:.6} rad/rad, kd = {:.6} s; filter {:.1} rad/s, damping {:.2}\n",
            r.gains.kp, r.gains.kd, r.filter_frequency, r.filter_damping
        ));
    }
    let engine = if opts.analytic_only {
        None
    } else {
        let run = run_engine(
            scene,
            &bicycle,
            dt,
            n,
            rider.as_ref(),
            signal.as_ref(),
            log_stride,
            opts.progress,
        )?;
        if let Some(t) = run.fell_at {
            events.push(crate::trace::Event {
                time: t,
                level: "warn",
                text: format!("engine bicycle fell (|roll| > {FALL_ROLL} rad) at t = {t:.3} s"),
            });
        }
        if let Some(e) = &run.error {
            let t = run.states.last().map_or(0.0, |s| s.time);
            events.push(crate::trace::Event {
                time: t,
                level: "error",
                text: format!("engine stopped: {e}"),
            });
        }
        Some(run)
    };
    let n_models = engine.as_ref().map_or(n, |e| e.states.len());
    let engine_steer = engine.as_ref().map(|e| {
        SampledSteer::new(
            dt,
            e.states.iter().map(|s| s.steer).collect(),
            e.states.iter().map(|s| s.steer_rate).collect(),
        )
    });
    let drive = if opts.analytic_only {
        DriveMode::ClosedLoop
    } else {
        sc.models.drive
    };
    if sc.models.replay_horizon.is_some() && drive != DriveMode::Replay {
        events.push(crate::trace::Event {
            time: 0.0,
            level: "warn",
            text: "models.replay_horizon is ignored: the models run closed_loop".into(),
        });
    }
    let mut models = Vec::new();
    for name in &sc.models.run {
        match run_model(
            name,
            scene,
            &bicycle,
            dt,
            n_models,
            drive,
            rider.as_ref(),
            signal.as_ref(),
            engine_steer.as_ref(),
            engine.as_ref().map_or(&[][..], |e| &e.states[..]),
        ) {
            Ok((drive, note, trajectory)) => {
                let metrics = engine
                    .as_ref()
                    .map(|e| metrics_of(e, &trajectory, drive, sc))
                    .unwrap_or_default();
                for (state, m) in &metrics {
                    if let Some(t) = m.divergence_time {
                        events.push(crate::trace::Event {
                            time: t,
                            level: "info",
                            text: format!(
                                "{name}: {state} error exceeds tolerance at t = {t:.3} s"
                            ),
                        });
                    }
                }
                models.push(ModelRun {
                    name: name.clone(),
                    drive,
                    note,
                    trajectory,
                    metrics,
                });
            }
            Err(e) => events.push(crate::trace::Event {
                time: 0.0,
                level: "warn",
                text: format!("{name} not run: {e}"),
            }),
        }
    }
    let residuals = engine
        .as_ref()
        .filter(|e| e.states.len() > 2)
        .and_then(|e| {
            HuangParameters::from_bicycle(&bicycle, sc.models.huang_inertia)
                .ok()
                .map(|p| p.with_eq19_inertia(sc.models.huang_eq19))
                .map(|p| residual_audit(&p, sc.models.huang_eq18, &e.states, dt))
        });
    events.sort_by(|a, b| a.time.total_cmp(&b.time));
    Ok(RunOutput {
        scene: scene.clone(),
        bicycle,
        dt,
        duration,
        engine,
        models,
        residuals,
        rider_gains: rider.map(|r| r.gains),
        reductions,
        events,
    })
}

fn metrics_of(
    e: &EngineRun,
    tr: &Trajectory,
    drive: DriveMode,
    sc: &crate::scene::Scene,
) -> BTreeMap<String, StateMetrics> {
    let time: Vec<f64> = e.states.iter().map(|s| s.time).collect();
    let col = |f: fn(&EngineState) -> f64| e.states.iter().map(f).collect::<Vec<f64>>();
    let tol = &sc.tolerances;
    let mut m = BTreeMap::new();
    m.insert(
        "roll".into(),
        compare::compare(&time, &col(|s| s.roll), &tr.roll, tol.roll),
    );
    m.insert(
        "roll_rate".into(),
        compare::compare(&time, &col(|s| s.roll_rate), &tr.roll_rate, tol.roll_rate),
    );
    m.insert(
        "yaw".into(),
        compare::compare(&time, &col(|s| s.yaw), &tr.yaw, tol.yaw),
    );
    // Steer is compared only where the model computes it (not when it was fed the engine's).
    if drive == DriveMode::ClosedLoop {
        m.insert(
            "steer".into(),
            compare::compare(&time, &col(|s| s.steer), &tr.steer, tol.steer),
        );
    }
    m
}

/// The reduction of the bicycle to each model's parameters, as printed in reports.
pub fn reductions_text(b: &Bicycle, reading: InertiaReading) -> anyhow::Result<String> {
    let mp = b.mass_properties();
    let mut s = String::new();
    s.push_str(&format!(
        "whole bicycle: m_T = {:.6} kg, mass centre x_T = {:.6} m, h = -z_T = {:.6} m; about the rear contact T_xx = {:.6}, T_xz = {:.6}, T_zz = {:.6} kg m^2\n",
        mp.total_mass, mp.x, mp.height(), mp.txx, mp.txz, mp.tzz
    ));
    match HuangParameters::from_bicycle(b, reading) {
        Ok(h) => s.push_str(&format!(
            "huang ({}): m = {:.6} kg, a = {:.6} m, h = {:.6} m, b = {:.6} m, I_xx = {:.6} kg m^2 (mass centre: {:.6}), I_yy = {:.6} kg m^2, I_zz = {:.6} kg m^2, g = {}\n",
            h.reading.name(), h.m, h.a, h.h, h.b, h.ixx, h.ixx_mass_centre, h.iyy, h.izz, h.g
        )),
        Err(e) => s.push_str(&format!("huang: {e}\n")),
    }
    match AstromParameters::from_bicycle(b) {
        Ok(a) => s.push_str(&format!(
            "astrom: m = {:.6} kg, a = {:.6} m, b = {:.6} m, h = {:.6} m, J = {:.6} kg m^2, D = {:.6} kg m^2\n",
            a.m, a.a, a.b, a.h, a.j, a.d
        )),
        Err(e) => s.push_str(&format!("astrom: {e}\n")),
    }
    match WhippleModel::from_bicycle(b) {
        Ok(w) => s.push_str(&format!(
            "whipple: M = {:?}, C1 = {:?}, K0 = {:?}, K2 = {:?}\n",
            w.m, w.c1, w.k0, w.k2
        )),
        Err(e) => s.push_str(&format!("whipple: {e}\n")),
    }
    Ok(s)
}
