//! The trial runner: one function from (arena, robot, controller, seeds) to an outcome and its
//! metrics (paper 6.1; MODELS.md sections 1 and 10). The loop is the one place where the parts
//! meet, in the data-flow order of STYLE.md:
//!
//! plume.step -> sensor.step at the sensor inlet -> (every sensor period) ADC sample ->
//! (every control period) controller.tick -> feedforward PWM -> world.step (motors, wheels,
//! rapier) -> pose -> success / left the field / time limit.
//!
//! Seeds: the environment seed drives the plume (stream 0) and the sensor's ADC noise
//! (stream 1); the controller seed drives the controller's own stream. Two controllers given the
//! same environment seed face the same plume realisation.
use rand::{RngExt as _, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::arena::{Arena, Boundary, Pose2};
use crate::controller::{Controller, ControllerSetup, Observation};
use crate::plume::Plume;
use crate::robot::Robot;
use crate::sensor::Mics5524;
use crate::world::{World, WorldError};

/// How a trial ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The robot came within the arena's success radius of the source.
    Success,
    /// The robot's centre left an open field.
    LeftField,
    /// The time limit ran out.
    Timeout,
    /// A state became NaN or infinite; see [`TrialResult::numerical_error`].
    NumericalError,
}

impl Outcome {
    /// The outcome's name as it is serialised: `success`, `left_field`, `timeout` or
    /// `numerical_error`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::LeftField => "left_field",
            Outcome::Timeout => "timeout",
            Outcome::NumericalError => "numerical_error",
        }
    }
}

/// The two seeds of a trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrialSeeds {
    /// Plume, meander and sensor noise.
    pub environment: u64,
    /// The controller's own random stream.
    pub controller: u64,
}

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

/// Where a numerical error appeared.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NumericalError {
    /// The physics step at which the non-finite value was found.
    pub step: u64,
    /// Simulated time of that step, s.
    pub t_s: f64,
    /// Where it was found: `plume` (the concentration at the sensor), `sensor`, `controller`
    /// (its velocity command) or `world` (the robot's state after a physics step).
    pub module: &'static str,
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
    /// Path length / start-to-source distance (1 for a straight path) [paper eq. 5.1]; NaN when
    /// the start is at the source.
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
    /// The wheels' true-speed factors drawn for this trial ([`wheel_factors`]); None when the
    /// robot's `motor.wheel_spread` is 0 (and then not serialised).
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
}

/// The environment's random streams for a seed: (plume, sensor noise).
pub fn environment_streams(seed: u64) -> (ChaCha8Rng, ChaCha8Rng) {
    let mut plume = ChaCha8Rng::seed_from_u64(seed);
    plume.set_stream(0);
    let mut noise = ChaCha8Rng::seed_from_u64(seed);
    noise.set_stream(1);
    (plume, noise)
}

/// Each wheel's true-speed factor (FL, FR, RL, RR) for a trial: 1 + `spread` z, z standard
/// normal, clipped to 3 `spread` either side of 1 and to at least 0.05, from stream 3 of the
/// environment seed (apart from the plume's and the sensor noise's). All 1 when `spread` is 0.
pub fn wheel_factors(spread: f64, environment_seed: u64) -> [f64; 4] {
    if spread <= 0.0 {
        return [1.0; 4];
    }
    let mut rng = ChaCha8Rng::seed_from_u64(environment_seed);
    rng.set_stream(3);
    std::array::from_fn(|_| {
        let z: f64 = rng.sample(rand_distr::StandardNormal);
        (1.0 + spread * z.clamp(-3.0, 3.0)).max(0.05)
    })
}

/// The controller's random stream for a seed.
pub fn controller_stream(seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(2);
    rng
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
    // Inputs changed in code since they were loaded are checked as the loaders check files.
    arena.validate()?;
    robot.validate()?;
    run_validated(arena, robot, controller, seeds, options)
}

/// [`run_trial`] on inputs already validated. The per-step finiteness checks below stay as a
/// second line: they name the module where a non-finite value first appears.
fn run_validated(
    arena: &Arena,
    robot: &Robot,
    controller: &mut dyn Controller,
    seeds: TrialSeeds,
    options: &TrialOptions,
) -> Result<TrialResult, TrialError> {
    let origin = || arena.display_origin().display().to_string();
    let start = *arena
        .starts
        .get(options.start_index)
        .ok_or_else(|| TrialError::NoSuchStart {
            arena: origin(),
            index: options.start_index,
            count: arena.starts.len(),
        })?;
    let scale = options.displacement_scale;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(TrialError::BadScale(scale));
    }
    let steps = &arena.steps;
    let sensor_params = robot.params.sensor.clone();
    if (sensor_params.sample_period_s - steps.sensor_s).abs() > 1e-9 {
        return Err(TrialError::SensorClock {
            robot: robot.params_path.display().to_string(),
            robot_s: sensor_params.sample_period_s,
            arena_s: steps.sensor_s,
        });
    }

    let mut world = World::new(arena, robot, start)?;
    let spread = robot.params.motor.wheel_spread;
    let factors = (spread > 0.0).then(|| wheel_factors(spread, seeds.environment));
    if let Some(f) = factors {
        world.set_wheel_factors(f);
    }
    let (plume_rng, mut noise_rng) = environment_streams(seeds.environment);
    let mut plume = Plume::new(arena, plume_rng);
    let mut sensor = Mics5524::new(sensor_params);

    // Upwind in the body frame at the start: the fan blows toward `direction`, so upwind is
    // opposite; the robot knows its start heading.
    let upwind_world = arena.wind.direction_rad + std::f64::consts::PI;
    let setup = ControllerSetup {
        control_period_s: steps.control_s,
        sensor_period_s: steps.sensor_s,
        upwind_body_rad: upwind_world - start.heading_rad,
        displacement_scale: scale,
    };
    controller.reset(&setup, controller_stream(seeds.controller));

    let plume_every = steps.physics_steps_in(steps.plume_s).max(1);
    let sensor_every = steps.physics_steps_in(steps.sensor_s).max(1);
    let control_every = steps.physics_steps_in(steps.control_s).max(1);
    let total_steps = steps.physics_steps_in(arena.time_limit_s);
    let dt = steps.physics_s;
    let plume_dt = plume_every as f64 * dt;
    let samples_per_tick = (control_every / sensor_every).max(1) as usize;

    let field = &arena.field;
    let open = field.boundary == Boundary::Open;
    let mut samples: Vec<f64> = Vec::with_capacity(samples_per_tick + 1);
    let mut state: &'static str = "start";
    let mut trajectory = Vec::new();
    if options.record_trajectory {
        trajectory.reserve((total_steps / sensor_every) as usize + 2);
    }
    let mut path_length = 0.0;
    let mut last = start;
    let mut outcome = Outcome::Timeout;
    let mut time_to_source = None;
    let mut numerical_error = None;
    let mut step: u64 = 0;
    let fail = |step: u64, module: &'static str| NumericalError {
        step,
        t_s: step as f64 * dt,
        module,
    };

    loop {
        // Sense: the plume and the sensor advance on the plume clock.
        if step.is_multiple_of(plume_every) {
            let (sx, sy) = world.sensor_position();
            let ppm = plume.concentration_ppm(sx, sy);
            if !ppm.is_finite() {
                numerical_error = Some(fail(step, "plume"));
                outcome = Outcome::NumericalError;
                break;
            }
            sensor.step(plume_dt, ppm);
            plume.step(plume_dt);
        }
        if step.is_multiple_of(sensor_every) && step > 0 {
            let v = sensor.sample(&mut noise_rng);
            // The ADC turns a NaN into count 0 (a float-to-int cast saturates), so the analog
            // state is checked too, or a broken sensor would read as clean air.
            if !v.is_finite() || !sensor.volts().is_finite() {
                numerical_error = Some(fail(step, "sensor"));
                outcome = Outcome::NumericalError;
                break;
            }
            samples.push(v);
            if options.record_trajectory {
                let p = world.pose();
                trajectory.push(TrajectoryRow {
                    t_s: step as f64 * dt,
                    x_m: p.x_m,
                    y_m: p.y_m,
                    heading_rad: p.heading_rad,
                    volts: v,
                    state,
                });
            }
        }
        // Decide: the controller sees the samples since its last tick.
        if step.is_multiple_of(control_every) {
            let motion = controller.tick(&Observation {
                t_s: step as f64 * dt,
                samples_v: &samples,
            });
            samples.clear();
            if !motion.velocity.is_finite() {
                numerical_error = Some(fail(step, "controller"));
                outcome = Outcome::NumericalError;
                break;
            }
            state = motion.state;
            world.command(motion.velocity);
        }
        if step >= total_steps {
            break;
        }
        // Act.
        world.step();
        step += 1;
        if !world.is_finite() {
            numerical_error = Some(fail(step, "world"));
            outcome = Outcome::NumericalError;
            break;
        }
        let p = world.pose();
        path_length += (p.x_m - last.x_m).hypot(p.y_m - last.y_m);
        last = p;
        if arena.distance_to_source(p.x_m, p.y_m) <= arena.success_radius_m {
            outcome = Outcome::Success;
            time_to_source = Some(step as f64 * dt);
            break;
        }
        if open && !field.contains(p.x_m, p.y_m) {
            outcome = Outcome::LeftField;
            break;
        }
    }
    let end = world.pose();
    let start_distance = arena.distance_to_source(start.x_m, start.y_m);
    Ok(TrialResult {
        outcome,
        time_to_source_s: time_to_source,
        end_time_s: step as f64 * dt,
        path_length_m: path_length,
        sinuosity: if start_distance > 0.0 {
            path_length / start_distance
        } else {
            f64::NAN
        },
        final_distance_m: arena.distance_to_source(end.x_m, end.y_m),
        start,
        end,
        numerical_error,
        wheel_factors: factors,
        trajectory,
    })
}

#[cfg(test)]
mod tests;
