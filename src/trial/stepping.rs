//! The stepping core: one loop that runs any body through the same clocks, seed streams,
//! sensor, plume, controller ticks, non-finite checks and outcome rules (paper 5-6; docs/MODELS.md
//! sections 1 and 10). Every run of the crate goes through it: a robot trial
//! ([`super::run_trial`]), a moth-scale point agent ([`super::run_point_trial`]), a behaviour of
//! its own (the training pipeline's synthetic moth) and runs of the plume alone (plume maps,
//! mean plumes: [`run_environment`]).
//!
//! One physics step `k` (time `t = k dt`), in data-flow order:
//! 1. **sense** (every plume step): the driver reads the plume at `t` (a [`Controller`]'s MiCS5524
//!    at the body's sensor inlet, or a [`Behaviour`]'s own senses), then every
//!    [`Observer::on_plume`], then the plume advances;
//! 2. **camera** (runs with [`Rules::camera_hz`]): [`Observer::on_frame`] at the body's pose, and
//!    the success check when the camera decides it ([`SuccessCheck::AtCameraFrames`]);
//! 3. **sample** (every sensor period, from `k = 1`): the ADC reads the sensor,
//!    [`Observer::on_sample`];
//! 4. **control** (every control period): the controller ticks on the samples since its last
//!    tick and commands the body;
//! 5. the time limit; then **move**: a behaviour commands the body, the body steps, its state
//!    is checked, the path grows, and ([`SuccessCheck::AfterEachStep`]) success or leaving an
//!    open field ends the run.
//!
//! A non-finite value ends the run as [`Outcome::NumericalError`] naming the module where it
//! appeared. What leaves a run (trajectory rows, recordings, maps, progress) leaves through
//! [`Observer`]s; seeds become streams in [`crate::seeds`] only.
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::arena::{Arena, Boundary};
use crate::controller::{Controller, ControllerFailure, ControllerSetup, Motion, Observation};
use crate::motion::{BodyVelocity, Pose2};
use crate::plume::Plume;
use crate::sensor::Mics5524;

use super::body::Body;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The body came within the arena's success radius of the source.
    Success,
    /// The body's centre left an open field.
    LeftField,
    /// The time limit ran out.
    Timeout,
    /// A state became NaN or infinite; see [`RunEnd::numerical_error`].
    NumericalError,
    /// The controller failed (an external program exited, crashed, printed what is not a
    /// command, or was silent past its reply timeout); see [`RunEnd::controller_error`].
    ControllerError,
}

impl Outcome {
    /// The outcome's name as it is serialised: `success`, `left_field`, `timeout`,
    /// `numerical_error` or `controller_error`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::LeftField => "left_field",
            Outcome::Timeout => "timeout",
            Outcome::NumericalError => "numerical_error",
            Outcome::ControllerError => "controller_error",
        }
    }

    /// True for the outcomes that say nothing about the strategy (`numerical_error`,
    /// `controller_error`): counted apart, neither a success nor a failure.
    pub fn is_error(&self) -> bool {
        matches!(self, Outcome::NumericalError | Outcome::ControllerError)
    }
}

/// Where a numerical error appeared.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NumericalError {
    /// The physics step at which the non-finite value was found.
    pub step: u64,
    /// Simulated time of that step, s.
    pub t_s: f64,
    /// Where it was found: `plume` (the concentration at the sensor), `sensor`, `controller`
    /// (its velocity command) or `world` (the body's state after a physics step).
    pub module: &'static str,
}

/// The clocks of a run, as whole numbers of physics steps (docs/MODELS.md 1: every clock is a
/// multiple of the physics step, which the arena loader checks).
#[derive(Debug, Clone, PartialEq)]
pub struct Clocks {
    /// The physics step, s.
    pub dt_s: f64,
    /// Physics steps per plume step.
    pub plume_every: u64,
    /// Physics steps per sensor sample.
    pub sensor_every: u64,
    /// Physics steps per control tick.
    pub control_every: u64,
    /// The last physics step of the run (the time limit).
    pub total_steps: u64,
}

impl Clocks {
    /// The arena's clocks (`[steps]`) up to its time limit.
    pub fn of_arena(arena: &Arena) -> Clocks {
        let steps = &arena.steps;
        Clocks {
            dt_s: steps.physics_s,
            plume_every: steps.physics_steps_in(steps.plume_s).max(1),
            sensor_every: steps.physics_steps_in(steps.sensor_s).max(1),
            control_every: steps.physics_steps_in(steps.control_s).max(1),
            total_steps: steps.physics_steps_in(arena.time_limit_s),
        }
    }

    /// The plume step, s.
    pub fn plume_dt_s(&self) -> f64 {
        self.plume_every as f64 * self.dt_s
    }
}

/// When success is judged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SuccessCheck {
    /// After every physics step (the robot's trials: the body's centre within the success
    /// radius).
    AfterEachStep,
    /// At every camera frame, as the wind tunnel's camera decides a moth's trial [paper 3.2].
    AtCameraFrames,
}

/// The outcome rules and the camera of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rules {
    /// When success is judged.
    pub success: SuccessCheck,
    /// A camera that reports the pose at this rate ([`Observer::on_frame`]), Hz; needed by
    /// [`SuccessCheck::AtCameraFrames`].
    pub camera_hz: Option<f64>,
}

impl Rules {
    /// The robot's rules: success after every step, no camera.
    pub const ROBOT: Rules = Rules {
        success: SuccessCheck::AfterEachStep,
        camera_hz: None,
    };
}

/// One sensor sample of a controller-driven body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulated time of the sample, s.
    pub t_s: f64,
    /// The body's pose at that time.
    pub pose: Pose2,
    /// The ADC reading, V.
    pub volts: f64,
    /// The controller's state label for the current period.
    pub state: &'static str,
}

/// What leaves a run. Every method has an empty default: implement the ones you need.
pub trait Observer {
    /// Every plume step, before the plume advances: the plume as it is at `t_s`, about to be
    /// stepped by `dt_s`.
    fn on_plume(&mut self, _t_s: f64, _dt_s: f64, _plume: &Plume) {}
    /// Every camera frame (number `frame`, from 0) of a run with a camera.
    fn on_frame(&mut self, _frame: u64, _t_s: f64, _pose: Pose2) {}
    /// Every sensor sample of a controller-driven body.
    fn on_sample(&mut self, _sample: &Sample) {}
    /// Every controller tick, after the controller answered: the body-frame command it holds
    /// from `t_s` to the next tick, with the controller's state label.
    fn on_command(&mut self, _t_s: f64, _motion: &Motion) {}
}

/// An agent with its own senses and behaviour, decided every physics step (the synthetic
/// moth), rather than a [`Controller`] ticked on sensor samples.
pub trait Behaviour {
    /// Every plume step: reads the plume at `t_s`, before it advances, with the body at `pose`.
    fn sense(&mut self, t_s: f64, pose: Pose2, plume: &Plume);
    /// Every physics step, before the body moves: the velocity for the step from `t_s` to
    /// `t_s + dt_s`.
    fn command(&mut self, t_s: f64, dt_s: f64) -> BodyVelocity;
}

/// A field of sensor voltages the body reads at its sensor inlet instead of the live plume: a
/// recorded array replayed, or a static map ([`crate::odour`]).
pub trait OdourField: Sync {
    /// The sensor's reading at (x, y) at time `t_s`, V.
    fn volts(&self, t_s: f64, x_m: f64, y_m: f64) -> f64;
    /// How long the field lasts, s: a record's length (a trial replays it from a random moment
    /// and wraps round, [`PhaseShifted`]), or None for a field that does not change.
    fn period_s(&self) -> Option<f64> {
        None
    }
}

/// A field read `offset_s` later, wrapping round its period: one trial's replay of a record
/// that begins at a moment of its own.
pub struct PhaseShifted<'a> {
    /// The field.
    pub field: &'a dyn OdourField,
    /// Where in the field the trial's time 0 falls, s.
    pub offset_s: f64,
}

impl OdourField for PhaseShifted<'_> {
    fn volts(&self, t_s: f64, x_m: f64, y_m: f64) -> f64 {
        let t = match self.field.period_s() {
            Some(p) if p > 0.0 => (t_s + self.offset_s).rem_euclid(p),
            _ => t_s,
        };
        self.field.volts(t, x_m, y_m)
    }
    fn period_s(&self) -> Option<f64> {
        self.field.period_s()
    }
}

/// What a controller-driven body senses. Built once per run, so its size does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Odour<'a> {
    /// The live plume, read by a MiCS5524 at the body's sensor inlet (every plume step), sampled
    /// by its ADC with noise.
    Live {
        /// The body's sensor.
        sensor: Mics5524,
        /// The sensor's ADC noise stream ([`crate::seeds::environment_streams`]).
        noise: ChaCha8Rng,
    },
    /// A field of voltages read at each sample; the run then needs no plume.
    Field(&'a dyn OdourField),
}

/// What drives the body. Built once per run, so its size does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Driver<'a> {
    /// A controller, ticked every control period on the samples of its odour source at the
    /// body's sensor inlet. The core resets it with `setup` and its stream before the first step.
    Controller {
        /// The controller.
        controller: &'a mut dyn Controller,
        /// What it is told at reset.
        setup: ControllerSetup,
        /// Its random stream ([`crate::seeds::controller_stream`]).
        rng: ChaCha8Rng,
        /// What it senses.
        odour: Odour<'a>,
    },
    /// A behaviour deciding every physics step.
    Behaviour(&'a mut dyn Behaviour),
}

/// How a run with a body ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunEnd {
    /// How it ended.
    pub outcome: Outcome,
    /// Physics steps taken.
    pub steps: u64,
    /// Simulated time at the end, s.
    pub end_time_s: f64,
    /// Time of success, s (successes only).
    pub time_to_source_s: Option<f64>,
    /// Length of the body centre's path, m.
    pub path_length_m: f64,
    /// The body's pose at the end.
    pub end: Pose2,
    /// Where a state became non-finite ([`Outcome::NumericalError`] only).
    pub numerical_error: Option<NumericalError>,
    /// Why the controller failed ([`Outcome::ControllerError`] only).
    pub controller_error: Option<ControllerFailure>,
}

/// The sense phase: the driver reads the plume, then the observers, then the plume advances.
/// A non-finite concentration at a controller's sensor is reported as `Err("plume")`.
fn sense(
    t_s: f64,
    dt_s: f64,
    plume: &mut Plume,
    agent: Option<(&Body, &mut Senses<'_, '_>)>,
    observers: &mut [&mut dyn Observer],
) -> Result<(), &'static str> {
    match agent {
        Some((body, Senses::Odour(Odour::Live { sensor, .. }))) => {
            let (sx, sy) = body.sensor_position();
            let ppm = plume.concentration_ppm(sx, sy);
            if !ppm.is_finite() {
                return Err("plume");
            }
            sensor.step(dt_s, ppm);
        }
        Some((body, Senses::Behaviour(b))) => b.sense(t_s, body.pose(), plume),
        Some((_, Senses::Odour(Odour::Field(_)))) | None => {}
    }
    for o in observers.iter_mut() {
        o.on_plume(t_s, dt_s, plume);
    }
    plume.step(dt_s);
    Ok(())
}

/// What a controller-driven body carries from one step of the core to the next.
struct Ticks {
    /// The samples since the controller's last tick, V.
    samples: Vec<f64>,
    /// The controller's state label for the current period.
    state: &'static str,
    /// A command the body takes up at a later step (a realtime program's latency).
    pending: Option<(u64, BodyVelocity)>,
}

/// What senses the plume and decides in one call of [`Core::advance`]: a controller-driven
/// body's odour source (the controller itself answers the ticks, outside the core), or a
/// behaviour deciding every physics step.
pub enum Senses<'s, 'o> {
    /// A controller-driven body's odour source; the run pauses at every control tick.
    Odour(&'s mut Odour<'o>),
    /// A behaviour: the run pauses only at its end.
    Behaviour(&'s mut dyn Behaviour),
}

/// Where [`Core::advance`] stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum Pause {
    /// A control tick: [`Core::observation`] holds the samples since the last one; answer it
    /// with [`Core::command`] before advancing again.
    Tick,
    /// The run is over.
    End(RunEnd),
}

/// The state a run of the core carries from one physics step to the next, apart from the parts
/// it moves (the body, the plume, the odour source), which every call is lent. [`run_agent`]
/// runs it to the end with a [`Controller`] answering its ticks; a caller that decides the
/// commands itself (an environment stepped from outside, one control period per call) drives
/// it with [`Core::advance`] and [`Core::command`], and the run is the same step for step.
pub struct Core {
    step: u64,
    ticks: Ticks,
    next_frame: u64,
    last: Pose2,
    path_length: f64,
    /// Paused at a control tick of `step`: its time-limit check and move follow the command.
    mid_step: bool,
    end: Option<RunEnd>,
}

impl Core {
    /// A run of `body` from the pose it was placed at, on `clocks`.
    pub fn new(clocks: &Clocks, body: &Body) -> Core {
        let samples_per_tick = (clocks.control_every / clocks.sensor_every).max(1) as usize;
        Core {
            step: 0,
            ticks: Ticks {
                samples: Vec::with_capacity(samples_per_tick + 1),
                state: "start",
                pending: None,
            },
            next_frame: 0,
            // The path begins at the pose the body was placed at, as given (a rapier body keeps
            // its pose in f32).
            last: body.start_pose(),
            path_length: 0.0,
            mid_step: false,
            end: None,
        }
    }

    /// The physics steps taken so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// The length of the body centre's path so far, m.
    pub fn path_length_m(&self) -> f64 {
        self.path_length
    }

    /// How the run ended, once it has.
    pub fn end(&self) -> Option<&RunEnd> {
        self.end.as_ref()
    }

    /// The samples of the tick the run is paused at (empty at the first tick, at time 0).
    pub fn observation(&self, clocks: &Clocks) -> Observation<'_> {
        Observation {
            t_s: self.step as f64 * clocks.dt_s,
            samples_v: &self.ticks.samples,
        }
    }

    /// Ends the run with `outcome` at the current step.
    fn finish(
        &mut self,
        clocks: &Clocks,
        body: &Body,
        outcome: Outcome,
        time_to_source_s: Option<f64>,
        numerical_error: Option<&'static str>,
        controller_error: Option<ControllerFailure>,
    ) -> Pause {
        let end = RunEnd {
            outcome,
            steps: self.step,
            end_time_s: self.step as f64 * clocks.dt_s,
            time_to_source_s,
            path_length_m: self.path_length,
            end: body.pose(),
            numerical_error: numerical_error.map(|module| NumericalError {
                step: self.step,
                t_s: self.step as f64 * clocks.dt_s,
                module,
            }),
            controller_error,
        };
        self.end = Some(end.clone());
        Pause::End(end)
    }

    /// Ends the run as a numerical error that appeared in `module` at the current step.
    fn non_finite(&mut self, clocks: &Clocks, body: &Body, module: &'static str) -> Pause {
        self.finish(
            clocks,
            body,
            Outcome::NumericalError,
            None,
            Some(module),
            None,
        )
    }

    /// Runs physics steps until the next control tick of a controller-driven body (the
    /// returned [`Pause::Tick`]) or the end of the run. Without a plume (a body reading an
    /// [`OdourField`]) the sense phase and [`Observer::on_plume`] are skipped; a behaviour or a
    /// live odour needs one (it then senses nothing). After the end it returns the same end.
    #[allow(clippy::too_many_arguments)]
    pub fn advance(
        &mut self,
        arena: &Arena,
        mut plume: Option<&mut Plume>,
        clocks: &Clocks,
        rules: &Rules,
        body: &mut Body,
        mut senses: Senses<'_, '_>,
        observers: &mut [&mut dyn Observer],
    ) -> Pause {
        if let Some(end) = &self.end {
            return Pause::End(end.clone());
        }
        let dt = clocks.dt_s;
        let at_source = |p: Pose2| arena.distance_to_source(p.x_m, p.y_m) <= arena.success_radius_m;
        loop {
            let step = self.step;
            let t = step as f64 * dt;
            if !self.mid_step {
                // 1. Sense.
                if step.is_multiple_of(clocks.plume_every)
                    && let Some(plume) = plume.as_deref_mut()
                    && let Err(module) = sense(
                        t,
                        clocks.plume_dt_s(),
                        plume,
                        Some((body, &mut senses)),
                        observers,
                    )
                {
                    return self.non_finite(clocks, body, module);
                }
                // 2. The camera.
                if let Some(hz) = rules.camera_hz.filter(|hz| *hz > 0.0)
                    && t + 1e-9 >= self.next_frame as f64 / hz
                {
                    let p = body.pose();
                    for o in observers.iter_mut() {
                        o.on_frame(self.next_frame, t, p);
                    }
                    self.next_frame += 1;
                    if rules.success == SuccessCheck::AtCameraFrames && at_source(p) {
                        return self.finish(clocks, body, Outcome::Success, Some(t), None, None);
                    }
                }
                if let Senses::Odour(odour) = &mut senses {
                    // 3. Sample.
                    if let Err(module) = self.sample(step, clocks, body, odour, observers) {
                        return self.non_finite(clocks, body, module);
                    }
                    // 4. Control: the caller answers the tick.
                    if step.is_multiple_of(clocks.control_every) {
                        self.mid_step = true;
                        return Pause::Tick;
                    }
                }
            }
            self.mid_step = false;
            if step >= clocks.total_steps {
                return self.finish(clocks, body, Outcome::Timeout, None, None, None);
            }
            // 5. Move.
            if let Senses::Behaviour(b) = &mut senses {
                body.command(b.command(t, dt));
            }
            if let Some((at, v)) = self.ticks.pending
                && step >= at
            {
                body.command(v);
                self.ticks.pending = None;
            }
            body.step(arena, dt);
            self.step += 1;
            if !body.is_finite() {
                return self.finish(
                    clocks,
                    body,
                    Outcome::NumericalError,
                    None,
                    Some("world"),
                    None,
                );
            }
            let p = body.pose();
            self.path_length += (p.x_m - self.last.x_m).hypot(p.y_m - self.last.y_m);
            self.last = p;
            if rules.success == SuccessCheck::AfterEachStep && at_source(p) {
                let t_end = self.step as f64 * dt;
                return self.finish(clocks, body, Outcome::Success, Some(t_end), None, None);
            }
            if arena.field.boundary == Boundary::Open && !arena.field.contains(p.x_m, p.y_m) {
                return self.finish(clocks, body, Outcome::LeftField, None, None, None);
            }
        }
    }

    /// Phase 3 of physics step `step` for a controller-driven body: the ADC reads the odour at
    /// the sensor (every sensor period, from step 1). A non-finite reading is `Err("sensor")`.
    #[inline]
    fn sample(
        &mut self,
        step: u64,
        clocks: &Clocks,
        body: &Body,
        odour: &mut Odour<'_>,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(), &'static str> {
        if !(step.is_multiple_of(clocks.sensor_every) && step > 0) {
            return Ok(());
        }
        let t = step as f64 * clocks.dt_s;
        let (v, finite) = match odour {
            // The ADC turns a NaN into count 0 (a float-to-int cast saturates), so the analog
            // state is checked too, or a broken sensor would read as clean air.
            Odour::Live { sensor, noise } => {
                let v = sensor.sample(noise);
                (v, v.is_finite() && sensor.volts().is_finite())
            }
            Odour::Field(field) => {
                let (sx, sy) = body.sensor_position();
                let v = field.volts(t, sx, sy);
                (v, v.is_finite())
            }
        };
        if !finite {
            return Err("sensor");
        }
        self.ticks.samples.push(v);
        let sample = Sample {
            t_s: t,
            pose: body.pose(),
            volts: v,
            state: self.ticks.state,
        };
        for o in observers.iter_mut() {
            o.on_sample(&sample);
        }
        Ok(())
    }

    /// Answers the control tick the run is paused at with the controller's motion (or its
    /// failure, which ends the run as [`Outcome::ControllerError`]): the body takes it up at
    /// once or after the motion's delay. A non-finite velocity ends the run as a numerical
    /// error of the `controller`. No effect unless the run is paused at a tick.
    pub fn command(
        &mut self,
        answer: Result<Motion, ControllerFailure>,
        clocks: &Clocks,
        body: &mut Body,
        observers: &mut [&mut dyn Observer],
    ) {
        if !self.mid_step || self.end.is_some() {
            return;
        }
        let motion = match answer {
            Ok(motion) => motion,
            Err(failure) => {
                self.finish(
                    clocks,
                    body,
                    Outcome::ControllerError,
                    None,
                    None,
                    Some(failure),
                );
                return;
            }
        };
        self.ticks.samples.clear();
        if !motion.velocity.is_finite() {
            self.finish(
                clocks,
                body,
                Outcome::NumericalError,
                None,
                Some("controller"),
                None,
            );
            return;
        }
        let t = self.step as f64 * clocks.dt_s;
        self.ticks.state = motion.state;
        for o in observers.iter_mut() {
            o.on_command(t, &motion);
        }
        if motion.delay_s > 0.0 {
            let later = (motion.delay_s / clocks.dt_s).ceil() as u64;
            self.ticks.pending = Some((self.step + later, motion.velocity));
        } else {
            self.ticks.pending = None;
            body.command(motion.velocity);
        }
    }
}

/// Runs `body`, driven by `driver`, in `arena` with `plume` until the rules end it or the time
/// limit of `clocks` runs out. A pure function of its inputs and the streams they hold. Without a
/// plume (a body reading an [`OdourField`]) the sense phase and [`Observer::on_plume`] are
/// skipped; a behaviour or a live odour needs one (it then senses nothing).
pub fn run_agent(
    arena: &Arena,
    mut plume: Option<&mut Plume>,
    clocks: &Clocks,
    rules: &Rules,
    body: &mut Body,
    driver: Driver<'_>,
    observers: &mut [&mut dyn Observer],
) -> RunEnd {
    let mut core = Core::new(clocks, body);
    match driver {
        Driver::Controller {
            controller,
            setup,
            rng,
            mut odour,
        } => {
            controller.reset(&setup, rng);
            loop {
                let senses = Senses::Odour(&mut odour);
                match core.advance(
                    arena,
                    plume.as_deref_mut(),
                    clocks,
                    rules,
                    body,
                    senses,
                    observers,
                ) {
                    Pause::Tick => {
                        let answer = controller.try_tick(&core.observation(clocks));
                        core.command(answer, clocks, body, observers);
                    }
                    Pause::End(end) => return end,
                }
            }
        }
        Driver::Behaviour(b) => loop {
            let senses = Senses::Behaviour(&mut *b);
            if let Pause::End(end) = core.advance(
                arena,
                plume.as_deref_mut(),
                clocks,
                rules,
                body,
                senses,
                observers,
            ) {
                return end;
            }
        },
    }
}

/// Runs the plume alone for `plume_steps` plume steps (of the arena's `steps.plume_s`), every
/// observer seeing each one before it advances; returns the plume as it is at the end.
pub fn run_environment(
    arena: &Arena,
    mut plume: Plume,
    plume_steps: u64,
    observers: &mut [&mut dyn Observer],
) -> Plume {
    let dt = arena.steps.plume_s;
    for k in 0..plume_steps {
        // Without a body nothing can fail: the plume's own state is the observers' business.
        let _ = sense(k as f64 * dt, dt, &mut plume, None, observers);
    }
    plume
}
