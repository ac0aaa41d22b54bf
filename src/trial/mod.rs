//! Trials: from (arena, body, controller, seeds) to an outcome and its metrics (paper 6.1;
//! docs/MODELS.md sections 1 and 10). Every run of the crate steps through this module's core
//! ([`run_agent`], [`stepping`]): [`run_trial`] runs the Mecanum robot, [`run_point_trial`] the
//! moth-scale point agent (both build the body, its sensor and the streams, and hand them to the
//! core), the training pipeline's synthetic moth drives its own [`Behaviour`]
//! ([`crate::dataset::run_trial`]), and [`run_environment`] runs the plume alone (plume maps,
//! mean plumes). The core's loop is the one place where the parts meet:
//!
//! plume.step -> sensor.step at the sensor inlet -> (every sensor period) ADC sample ->
//! (every control period) controller.tick -> the body (the robot: feedforward PWM -> motors,
//! wheels, rapier) -> pose -> success / left the field / time limit.
//!
//! Seeds: the environment seed drives the plume, the sensor's ADC noise and the wheels' speed
//! factors; the controller seed drives the controller's own stream ([`crate::seeds`]).
//! Two controllers given the same environment seed face the same plume realisation.
use rand::RngExt as _;
use serde::Serialize;

use crate::arena::{Arena, Pose2, ValidArena};
use crate::controller::{Controller, ControllerFailure, ControllerSetup, Pace};
use crate::plume::Plume;
use crate::robot::{Robot, ValidRobot};
use crate::seeds;
use crate::sensor::{Mics5524, Mics5524Params};
use crate::world::{World, WorldError};

mod body;
mod episode;
pub mod stepping;

pub use crate::seeds::{TrialSeeds, controller_stream, environment_streams};
pub use body::{Body, PointAgent, PointBody};
pub use episode::{Episode, EpisodeSensing, SharedField};
pub use stepping::{
    Behaviour, Clocks, Core, Driver, NumericalError, Observer, Odour, OdourField, Outcome, Pause,
    PhaseShifted, Rules, RunEnd, Sample, Senses, SuccessCheck, run_agent, run_environment,
};

/// Choices of one trial beyond the arena and robot files.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialOptions {
    /// Which of the arena's start poses.
    pub start_index: usize,
    /// Robot metres per moth metre (the robot file's value unless overridden).
    pub displacement_scale: f64,
    /// Keep the trajectory (one row per sensor sample).
    pub record_trajectory: bool,
}

/// One row of a trajectory, at the sensor's sample times.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrajectoryRow {
    /// Simulated time of the sample, s.
    pub t_s: f64,
    /// x of the robot's centre in the arena's world frame, m.
    pub x_m: f64,
    /// y of the robot's centre in the arena's world frame, m.
    pub y_m: f64,
    /// Heading of the robot, rad, counter-clockwise from +x.
    pub heading_rad: f64,
    /// The sensor sample taken at this time.
    pub volts: f64,
    /// The controller's state label for the current period.
    pub state: &'static str,
}

/// The outcome and metrics of one trial.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialResult {
    /// How the trial ended.
    pub outcome: Outcome,
    /// Time of success, s (None unless the outcome is a success).
    pub time_to_source_s: Option<f64>,
    /// Simulated time when the trial ended, s.
    pub end_time_s: f64,
    /// Length of the robot centre's path, m.
    pub path_length_m: f64,
    /// The sinuosity index [paper eq. 5.1]: path length over the shortest path to success, the
    /// straight distance from the start to the success circle, so 1 for a straight approach to
    /// the source and more the more the path winds; NaN when the start is inside the circle.
    pub sinuosity: f64,
    /// Distance from the robot centre to the source at the end, m.
    pub final_distance_m: f64,
    /// The start pose, in the arena's world frame.
    pub start: Pose2,
    /// The robot's pose when the trial ended, in the arena's world frame.
    pub end: Pose2,
    /// Where a state became NaN or infinite (Some exactly when the outcome is
    /// [`Outcome::NumericalError`]).
    pub numerical_error: Option<NumericalError>,
    /// Why the controller failed (Some exactly when the outcome is
    /// [`Outcome::ControllerError`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller_error: Option<ControllerFailure>,
    /// The wheels' true-speed factors of this trial: the robot's `motor.gains` times the draw of
    /// [`wheel_factors`]; None when the robot has no `motor.wheel_spread` and unit gains (and
    /// then not serialised).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel_factors: Option<[f64; 4]>,
    /// One row per sensor sample when [`TrialOptions::record_trajectory`] is set, else empty.
    /// Not serialised.
    #[serde(skip)]
    pub trajectory: Vec<TrajectoryRow>,
}

/// Why a trial could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrialError {
    /// [`TrialOptions::start_index`] is not one of the arena's start poses.
    #[error("{arena}: start index {index} does not exist (the arena has {count} start poses)")]
    NoSuchStart {
        /// The arena, as [`Arena::display_origin`] names it.
        arena: String,
        /// The start index asked for.
        index: usize,
        /// How many start poses the arena has.
        count: usize,
    },
    /// No pose drawn from the arena's `[start_region]` was clear of the success circle, the
    /// obstacles and the walls.
    #[error(
        "{arena}: none of {draws} poses drawn from [start_region] leaves room for the body (clear of the success circle, the obstacles and the walls): widen or move the region"
    )]
    NoRoomInStartRegion {
        /// The arena, as [`Arena::display_origin`] names it.
        arena: String,
        /// How many poses were drawn.
        draws: usize,
    },
    /// [`TrialOptions::displacement_scale`] is not a finite positive number; holds it.
    #[error("the displacement scale must be a positive number, got {0}")]
    BadScale(f64),
    /// The robot's sensor sample period differs from the arena's sensor step (by more than
    /// 1 ns).
    #[error(
        "{robot}: `sensor.sample_period_s` = {robot_s} s differs from the arena's steps.sensor_s = {arena_s} s; the trial samples on the arena's clock, so make them equal"
    )]
    SensorClock {
        /// The robot's parameter (TOML) file.
        robot: String,
        /// The robot's `sensor.sample_period_s`, s.
        robot_s: f64,
        /// The arena's `steps.sensor_s`, s.
        arena_s: f64,
    },
    /// The world could not be built: the robot overlaps a wall or an obstacle at the start
    /// pose, or its footprint is not a valid convex shape.
    #[error(transparent)]
    World(#[from] WorldError),
    /// The arena fails [`Arena::validate`] (for example a value set in code to NaN).
    #[error(transparent)]
    Arena(#[from] crate::arena::ArenaError),
    /// The robot fails [`Robot::validate`] (for example a value set in code to NaN).
    #[error(transparent)]
    Robot(#[from] crate::robot::RobotError),
    /// The point agent's parameters (or its sensor's) are invalid.
    #[error("point agent: field `{field}`: {problem}")]
    InvalidAgent {
        /// The field, e.g. `max_speed_mps` or `sensor.tau_rise_s`.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
}

/// The displacement scale derived from the moth's and `robot`'s speeds for a control period of
/// `control_period_s`, s: where the robot meets the moth, the moth's top walking speed becomes
/// the robot's top speed in every direction ([`crate::controller::derived_displacement_scale`]
/// of [`Robot::max_omnidirectional_speed_mps`]).
pub fn derived_displacement_scale(robot: &Robot, control_period_s: f64) -> f64 {
    crate::controller::derived_displacement_scale(
        robot.max_omnidirectional_speed_mps(),
        control_period_s,
    )
}

/// Each wheel's true-speed factor (FL, FR, RL, RR) for a trial: 1 + `spread` z, z standard
/// normal, clipped to 3 `spread` either side of 1 and to at least 0.05, from stream 3 of the
/// environment seed (apart from the plume's and the sensor noise's). All 1 when `spread` is 0.
pub fn wheel_factors(spread: f64, environment_seed: u64) -> [f64; 4] {
    if spread <= 0.0 {
        return [1.0; 4];
    }
    let mut rng = seeds::stream(environment_seed, seeds::WHEELS);
    std::array::from_fn(|_| {
        let z: f64 = rng.sample(rand_distr::StandardNormal);
        (1.0 + spread * z.clamp(-3.0, 3.0)).max(0.05)
    })
}

/// Runs one closed-loop trial. A pure function of its inputs and seeds. The arena and the robot
/// are validated first (as their loaders validate files), so a value set in code to NaN is an
/// error naming it, not a simulation.
pub fn run_trial(
    arena: &Arena,
    robot: &Robot,
    controller: &mut dyn Controller,
    seeds: TrialSeeds,
    options: &TrialOptions,
) -> Result<TrialResult, TrialError> {
    run_trial_observed(arena, robot, controller, seeds, options, &mut [])
}

/// [`run_trial`], with `observers` watching the run as well (a replay's recorder, say).
pub fn run_trial_observed(
    arena: &Arena,
    robot: &Robot,
    controller: &mut dyn Controller,
    seeds: TrialSeeds,
    options: &TrialOptions,
    observers: &mut [&mut dyn Observer],
) -> Result<TrialResult, TrialError> {
    // Inputs changed in code since they were loaded are checked as the loaders check files.
    arena.validate()?;
    robot.validate()?;
    run_validated(arena, robot, controller, seeds, options, observers)
}

/// [`run_trial_observed`] of an arena and a robot that were validated when they were made (an
/// experiment's setup): they are not checked again.
pub fn run_valid_trial(
    arena: &ValidArena,
    robot: &ValidRobot,
    controller: &mut dyn Controller,
    seeds: TrialSeeds,
    options: &TrialOptions,
    observers: &mut [&mut dyn Observer],
) -> Result<TrialResult, TrialError> {
    run_validated(arena, robot, controller, seeds, options, observers)
}

/// [`run_trial`] on inputs already validated. The core's per-step finiteness checks stay as a
/// second line: they name the module where a non-finite value first appears.
fn run_validated(
    arena: &Arena,
    robot: &Robot,
    controller: &mut dyn Controller,
    seeds: TrialSeeds,
    options: &TrialOptions,
    observers: &mut [&mut dyn Observer],
) -> Result<TrialResult, TrialError> {
    let (mut body, sensor, factors) = robot_body(arena, robot, seeds, options)?;
    let mut result = run_body(
        arena,
        &mut body,
        Pace::PerControlPeriod,
        OdourChoice::Live(sensor),
        controller,
        seeds,
        options,
        observers,
    )?;
    result.wheel_factors = factors;
    Ok(result)
}

/// The robot of a trial placed at its start (drawn from the arena's start region when it has
/// one), with its sensor's parameters and the wheels' true-speed factors when they differ from 1.
fn robot_body(
    arena: &Arena,
    robot: &Robot,
    seeds: TrialSeeds,
    options: &TrialOptions,
) -> Result<(Body, Mics5524Params, Option<[f64; 4]>), TrialError> {
    let start = start_pose(arena, options)?;
    // Whether the robot fits at all comes before whether its clocks match.
    let mut world = match &arena.start_region {
        None => World::new(arena, robot, start)?,
        Some(region) => {
            let mut draws = StartDraws::new(arena, region, seeds);
            loop {
                let pose = draws.next(0.0)?;
                match World::new(arena, robot, pose) {
                    Ok(world) => break world,
                    // The footprint overlaps a wall or an obstacle there: draw again.
                    Err(WorldError::StartOverlaps { .. }) => continue,
                    Err(e) => return Err(e.into()),
                }
            }
        }
    };
    let steps = &arena.steps;
    let sensor_params = robot.params.sensor.clone();
    if (sensor_params.sample_period_s - steps.sensor_s).abs() > 1e-9 {
        return Err(TrialError::SensorClock {
            robot: robot.params_path.display().to_string(),
            robot_s: sensor_params.sample_period_s,
            arena_s: steps.sensor_s,
        });
    }
    let spread = robot.params.motor.wheel_spread;
    let gains = robot.params.motor.gains;
    // The wheels' true-speed factors: the robot's fixed gains, times a per-trial draw when the
    // robot has a spread. Recorded in the row when either differs from 1.
    let factors = if spread > 0.0 {
        let drawn = wheel_factors(spread, seeds.environment);
        Some(std::array::from_fn(|i| gains[i] * drawn[i]))
    } else {
        (gains != [1.0; 4]).then_some(gains)
    };
    if let Some(f) = factors {
        world.set_wheel_factors(f);
    }
    Ok((Body::Robot(Box::new(world)), sensor_params, factors))
}

/// What the moth-scale point agent senses.
#[derive(Clone, Copy)]
pub enum Sensing<'a> {
    /// The live synthetic plume through a MiCS5524 of these parameters at its antennae (its
    /// `sample_period_s` is taken from the arena's `steps.sensor_s`).
    Live(&'a Mics5524Params),
    /// A field of voltages (a replayed array record, or a static mean map: [`crate::odour`]),
    /// read at every sample at the antennae; the trial then runs no plume.
    Field(&'a dyn OdourField),
}

/// Runs one closed-loop trial of the moth-scale point agent `agent` (a kinematic point: it moves
/// as commanded within its speed and turn limits; walls and obstacles stop it; it may start on a
/// wall line), sensing `sensing`. A pure function of its inputs and seeds, like [`run_trial`].
pub fn run_point_trial(
    arena: &Arena,
    agent: &PointAgent,
    sensing: Sensing<'_>,
    controller: &mut dyn Controller,
    seeds: TrialSeeds,
    options: &TrialOptions,
) -> Result<TrialResult, TrialError> {
    run_point_trial_observed(arena, agent, sensing, controller, seeds, options, &mut [])
}

/// [`run_point_trial`], with `observers` watching the run as well.
#[allow(clippy::too_many_arguments)]
pub fn run_point_trial_observed(
    arena: &Arena,
    agent: &PointAgent,
    sensing: Sensing<'_>,
    controller: &mut dyn Controller,
    seeds: TrialSeeds,
    options: &TrialOptions,
    observers: &mut [&mut dyn Observer],
) -> Result<TrialResult, TrialError> {
    arena.validate()?;
    run_point_validated(arena, agent, sensing, controller, seeds, options, observers)
}

/// [`run_point_trial_observed`] in an arena validated when it was made (an experiment's setup):
/// it is not checked again.
#[allow(clippy::too_many_arguments)]
pub fn run_valid_point_trial(
    arena: &ValidArena,
    agent: &PointAgent,
    sensing: Sensing<'_>,
    controller: &mut dyn Controller,
    seeds: TrialSeeds,
    options: &TrialOptions,
    observers: &mut [&mut dyn Observer],
) -> Result<TrialResult, TrialError> {
    run_point_validated(arena, agent, sensing, controller, seeds, options, observers)
}

/// [`run_point_trial`] in an arena already validated; the agent and its sensor, which a trial
/// derives from the arena's clocks, are checked here.
#[allow(clippy::too_many_arguments)]
fn run_point_validated(
    arena: &Arena,
    agent: &PointAgent,
    sensing: Sensing<'_>,
    controller: &mut dyn Controller,
    seeds: TrialSeeds,
    options: &TrialOptions,
    observers: &mut [&mut dyn Observer],
) -> Result<TrialResult, TrialError> {
    let (mut body, odour) = point_body(arena, agent, sensing, seeds, options)?;
    run_body(
        arena, &mut body, agent.pace, odour, controller, seeds, options, observers,
    )
}

/// The point agent of a trial placed at its start, with what it senses; the agent and its
/// sensor are checked here.
fn point_body<'f>(
    arena: &Arena,
    agent: &PointAgent,
    sensing: Sensing<'f>,
    seeds: TrialSeeds,
    options: &TrialOptions,
) -> Result<(Body, OdourChoice<'f>), TrialError> {
    let invalid = |(field, problem): (String, String)| TrialError::InvalidAgent { field, problem };
    agent.validate().map_err(invalid)?;
    let odour = match sensing {
        Sensing::Live(sensor) => {
            let sensor = Mics5524Params {
                sample_period_s: arena.steps.sensor_s,
                ..sensor.clone()
            };
            sensor
                .validate()
                .map_err(|(f, p)| invalid((format!("sensor.{f}"), p)))?;
            OdourChoice::Live(sensor)
        }
        Sensing::Field(field) => OdourChoice::Field(field),
    };
    let mut start = start_pose(arena, options)?;
    if let Some(region) = &arena.start_region {
        start = StartDraws::new(arena, region, seeds).next(agent.body_radius_m)?;
    }
    if let Some(k) = arena
        .obstacles
        .iter()
        .position(|o| o.signed_distance(start.x_m, start.y_m) < agent.body_radius_m)
    {
        return Err(TrialError::World(WorldError::StartOverlaps {
            arena: arena.display_origin().display().to_string(),
            x: start.x_m,
            y: start.y_m,
            what: format!("obstacle[{k}]"),
        }));
    }
    Ok((Body::Point(agent.body_at(start)), odour))
}

/// The odour source of [`run_body`], validated.
enum OdourChoice<'a> {
    Live(Mics5524Params),
    Field(&'a dyn OdourField),
}

/// Start poses drawn uniformly from an arena's `[start_region]` from the trial's own stream
/// ([`seeds::START_POSE`] of the environment seed), each drawn again while it lies inside the
/// success circle or within a body's clearance of an obstacle, at most [`START_DRAWS`] times.
struct StartDraws<'a> {
    arena: &'a Arena,
    region: &'a crate::arena::StartRegion,
    rng: rand_chacha::ChaCha8Rng,
    drawn: usize,
}

/// How many poses a trial may draw from its arena's start region before it gives up.
pub const START_DRAWS: usize = 1000;

impl<'a> StartDraws<'a> {
    fn new(arena: &'a Arena, region: &'a crate::arena::StartRegion, seeds: TrialSeeds) -> Self {
        StartDraws {
            arena,
            region,
            rng: seeds::stream(seeds.environment, seeds::START_POSE),
            drawn: 0,
        }
    }

    /// The next pose clear of the success circle and, by `clearance_m`, of the obstacles.
    fn next(&mut self, clearance_m: f64) -> Result<Pose2, TrialError> {
        use rand::RngExt;
        let (r, a) = (self.region, self.arena);
        while self.drawn < START_DRAWS {
            self.drawn += 1;
            let along = r.along_m * self.rng.random_range(-1.0..=1.0);
            let across = r.across_m * self.rng.random_range(-1.0..=1.0);
            let turn = r.heading_spread_rad * self.rng.random_range(-1.0..=1.0);
            let [x, y] = r.at(a.wind.direction_rad, along, across);
            let clear = a.distance_to_source(x, y) > a.success_radius_m
                && a.field.contains(x, y)
                && a.obstacles
                    .iter()
                    .all(|o| o.signed_distance(x, y) >= clearance_m);
            if clear {
                return Ok(Pose2 {
                    x_m: x,
                    y_m: y,
                    heading_rad: r.heading_rad + turn,
                });
            }
        }
        Err(TrialError::NoRoomInStartRegion {
            arena: a.display_origin().display().to_string(),
            draws: START_DRAWS,
        })
    }
}

/// The start pose `options` names, after checking the scale.
fn start_pose(arena: &Arena, options: &TrialOptions) -> Result<Pose2, TrialError> {
    let start = *arena
        .starts
        .get(options.start_index)
        .ok_or_else(|| TrialError::NoSuchStart {
            arena: arena.display_origin().display().to_string(),
            index: options.start_index,
            count: arena.starts.len(),
        })?;
    crate::controller::check_scale(options.displacement_scale)
        .map_err(|e| TrialError::BadScale(e.0))?;
    Ok(start)
}

/// A controller-driven body through the core, from its start pose: streams, sensor, controller
/// setup, trajectory.
#[allow(clippy::too_many_arguments)]
fn run_body(
    arena: &Arena,
    body: &mut Body,
    pace: Pace,
    odour: OdourChoice<'_>,
    controller: &mut dyn Controller,
    seeds: TrialSeeds,
    options: &TrialOptions,
    extra: &mut [&mut dyn Observer],
) -> Result<TrialResult, TrialError> {
    let start = body.start_pose();
    let clocks = Clocks::of_arena(arena);
    let (plume_rng, noise) = environment_streams(seeds.environment);
    let (mut plume, odour) = match odour {
        OdourChoice::Live(sensor) => (
            Some(Plume::new(arena, plume_rng)),
            Odour::Live {
                sensor: Mics5524::new(sensor),
                noise,
            },
        ),
        OdourChoice::Field(field) => (None, Odour::Field(field)),
    };
    let shifted;
    let odour = match odour {
        Odour::Field(field) => match phase_offset(field, seeds) {
            Some(offset_s) => {
                shifted = PhaseShifted { field, offset_s };
                Odour::Field(&shifted)
            }
            None => Odour::Field(field),
        },
        other => other,
    };
    let setup = controller_setup(arena, start, options, pace);
    let driver = Driver::Controller {
        controller,
        setup,
        rng: controller_stream(seeds.controller),
        odour,
    };
    let mut recorder = TrajectoryRecorder::default();
    if options.record_trajectory {
        recorder
            .rows
            .reserve((clocks.total_steps / clocks.sensor_every) as usize + 2);
    }
    let mut observers: Vec<&mut dyn Observer> = Vec::new();
    if options.record_trajectory {
        observers.push(&mut recorder);
    }
    for o in extra.iter_mut() {
        observers.push(&mut **o);
    }
    let end = run_agent(
        arena,
        plume.as_mut(),
        &clocks,
        &Rules::ROBOT,
        body,
        driver,
        &mut observers,
    );
    Ok(TrialResult::from_run(arena, start, end, recorder.rows))
}

/// Where in a recorded field (one with a period) a trial's time 0 falls, s: a record is replayed
/// from a moment of the trial's own (stream 4 of the environment seed), so trials of a
/// deterministic strategy differ as they would entering the tunnel at different times. None for
/// a field that does not change.
fn phase_offset(field: &dyn OdourField, seeds: TrialSeeds) -> Option<f64> {
    let period = field.period_s()?;
    let mut rng = seeds::stream(seeds.environment, seeds::ODOUR_PHASE);
    let u: f64 = rng.random();
    Some(u * period)
}

/// What a trial's controller is told at reset, for a body that starts at `start`.
fn controller_setup(
    arena: &Arena,
    start: Pose2,
    options: &TrialOptions,
    pace: Pace,
) -> ControllerSetup {
    // Upwind in the body frame at the start: the fan blows toward `direction`, so upwind is
    // opposite; the body knows its start heading.
    let upwind_world = arena.wind.direction_rad + std::f64::consts::PI;
    ControllerSetup {
        control_period_s: arena.steps.control_s,
        sensor_period_s: arena.steps.sensor_s,
        upwind_body_rad: upwind_world - start.heading_rad,
        displacement_scale: options.displacement_scale,
        pace,
    }
}

/// Keeps one [`TrajectoryRow`] per sensor sample.
#[derive(Debug, Default)]
struct TrajectoryRecorder {
    rows: Vec<TrajectoryRow>,
}

impl Observer for TrajectoryRecorder {
    fn on_sample(&mut self, s: &Sample) {
        self.rows.push(TrajectoryRow {
            t_s: s.t_s,
            x_m: s.pose.x_m,
            y_m: s.pose.y_m,
            heading_rad: s.pose.heading_rad,
            volts: s.volts,
            state: s.state,
        });
    }
}

impl TrialResult {
    /// The metrics of a run of the core that began at `start`.
    fn from_run(arena: &Arena, start: Pose2, end: RunEnd, trajectory: Vec<TrajectoryRow>) -> Self {
        // The shortest path to success ends on the success circle, not at the source.
        let shortest = arena.distance_to_source(start.x_m, start.y_m) - arena.success_radius_m;
        TrialResult {
            outcome: end.outcome,
            time_to_source_s: end.time_to_source_s,
            end_time_s: end.end_time_s,
            path_length_m: end.path_length_m,
            sinuosity: if shortest > 0.0 {
                end.path_length_m / shortest
            } else {
                f64::NAN
            },
            final_distance_m: arena.distance_to_source(end.end.x_m, end.end.y_m),
            start,
            end: end.end,
            numerical_error: end.numerical_error,
            controller_error: end.controller_error,
            wheel_factors: None,
            trajectory,
        }
    }
}

#[cfg(test)]
mod tests;
