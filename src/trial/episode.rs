//! A trial stepped from outside, one control period at a time: the caller (a reinforcement
//! learner, an environment API, a test) decides each command instead of a [`Controller`].
//!
//! An [`Episode`] owns everything a trial needs between two ticks (its arena, body, plume,
//! sensor and the core's state), so it can be held across calls. It is built exactly as
//! [`super::run_trial`] and [`super::run_point_trial`] build a trial, from the same inputs and
//! seeds, and it steps through the same core ([`super::Core`]): answering every tick with what a
//! controller reset on [`Episode::setup`] and [`Episode::controller_stream`] answers gives that
//! controller's trial, row for row.
//!
//! [`Controller`]: crate::controller::Controller
use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use super::{
    Body, Clocks, Core, Observer, Odour, OdourChoice, OdourField, Pause, PhaseShifted, PointAgent,
    Rules, RunEnd, Senses, TrajectoryRecorder, TrajectoryRow, TrialError, TrialOptions,
    TrialResult, TrialSeeds, controller_setup, controller_stream, environment_streams,
    phase_offset, point_body, robot_body,
};
use crate::arena::{Arena, Pose2, ValidArena};
use crate::controller::{ControllerFailure, ControllerSetup, Motion, Observation, Pace};
use crate::plume::Plume;
use crate::robot::ValidRobot;
use crate::sensor::{Mics5524, Mics5524Params};

/// A field of sensor voltages an episode shares with others (a replayed record, a mean map).
pub type SharedField = Arc<dyn OdourField + Send + Sync>;

/// What an episode's point agent senses.
#[derive(Clone)]
pub enum EpisodeSensing<'a> {
    /// The live plume through a MiCS5524 of these parameters (its sample period is the arena's).
    Live(&'a Mics5524Params),
    /// A field of voltages, replayed from a moment of the trial's own when it has a period.
    Field(SharedField),
}

/// What an episode senses, owned (one per episode, so its size does not matter).
#[allow(clippy::large_enum_variant)]
enum Sensed {
    Live(Odour<'static>),
    Field {
        field: SharedField,
        offset_s: Option<f64>,
    },
}

/// One trial, stepped one control period at a time ([`Episode::advance`], then
/// [`Episode::command`] with the body-frame motion for the next period).
pub struct Episode {
    arena: ValidArena,
    clocks: Clocks,
    body: Body,
    plume: Option<Plume>,
    sensed: Sensed,
    core: Core,
    setup: ControllerSetup,
    controller_seed: u64,
    recorder: Option<TrajectoryRecorder>,
    start: Pose2,
    wheel_factors: Option<[f64; 4]>,
}

impl Episode {
    /// The robot's trial in `arena` with `seeds` and `options`, as [`super::run_valid_trial`]
    /// builds it, paused before its first step.
    ///
    /// # Errors
    /// As [`super::run_valid_trial`]: no such start, no room in the start region, a bad scale,
    /// the robot's sensor clock against the arena's, or the robot overlapping a wall.
    pub fn robot(
        arena: &ValidArena,
        robot: &ValidRobot,
        seeds: TrialSeeds,
        options: &TrialOptions,
    ) -> Result<Episode, TrialError> {
        let (body, sensor, factors) = robot_body(arena, robot, seeds, options)?;
        let sensed = OwnedChoice::Live(sensor);
        Ok(Episode::new(
            arena,
            body,
            Pace::PerControlPeriod,
            sensed,
            seeds,
            options,
            factors,
        ))
    }

    /// The moth-scale point agent's trial in `arena`, as [`super::run_valid_point_trial`]
    /// builds it, paused before its first step.
    ///
    /// # Errors
    /// As [`super::run_valid_point_trial`]: an invalid agent or sensor, no such start, no room
    /// in the start region, a bad scale, a start inside an obstacle.
    pub fn point(
        arena: &ValidArena,
        agent: &PointAgent,
        sensing: EpisodeSensing<'_>,
        seeds: TrialSeeds,
        options: &TrialOptions,
    ) -> Result<Episode, TrialError> {
        let (body, sensed) = match &sensing {
            EpisodeSensing::Live(params) => {
                let (body, odour) =
                    point_body(arena, agent, super::Sensing::Live(params), seeds, options)?;
                match odour {
                    OdourChoice::Live(sensor) => (body, OwnedChoice::Live(sensor)),
                    OdourChoice::Field(_) => unreachable!("a live sensing gives a live odour"),
                }
            }
            EpisodeSensing::Field(field) => {
                let (body, _) = point_body(
                    arena,
                    agent,
                    super::Sensing::Field(field.as_ref()),
                    seeds,
                    options,
                )?;
                (body, OwnedChoice::Field(field.clone()))
            }
        };
        Ok(Episode::new(
            arena, body, agent.pace, sensed, seeds, options, None,
        ))
    }

    fn new(
        arena: &ValidArena,
        body: Body,
        pace: Pace,
        sensed: OwnedChoice,
        seeds: TrialSeeds,
        options: &TrialOptions,
        wheel_factors: Option<[f64; 4]>,
    ) -> Episode {
        let start = body.start_pose();
        let clocks = Clocks::of_arena(arena);
        let (plume_rng, noise) = environment_streams(seeds.environment);
        let (plume, sensed) = match sensed {
            OwnedChoice::Live(sensor) => (
                Some(Plume::new(arena, plume_rng)),
                Sensed::Live(Odour::Live {
                    sensor: Mics5524::new(sensor),
                    noise,
                }),
            ),
            OwnedChoice::Field(field) => {
                let offset_s = phase_offset(field.as_ref(), seeds);
                (None, Sensed::Field { field, offset_s })
            }
        };
        let recorder = options.record_trajectory.then(|| {
            let mut r = TrajectoryRecorder::default();
            r.rows
                .reserve((clocks.total_steps / clocks.sensor_every) as usize + 2);
            r
        });
        Episode {
            arena: arena.clone(),
            core: Core::new(&clocks, &body),
            clocks,
            body,
            plume,
            sensed,
            setup: controller_setup(arena, start, options, pace),
            controller_seed: seeds.controller,
            recorder,
            start,
            wheel_factors,
        }
    }

    /// Runs physics steps to the next control tick ([`Pause::Tick`]: read
    /// [`Episode::observation`], then answer with [`Episode::command`]) or to the end of the
    /// trial ([`Pause::End`], returned again by every later call).
    pub fn advance(&mut self) -> Pause {
        let rules = Rules::ROBOT;
        with_recorder(&mut self.recorder, |observers| match &mut self.sensed {
            Sensed::Live(odour) => self.core.advance(
                &self.arena,
                self.plume.as_mut(),
                &self.clocks,
                &rules,
                &mut self.body,
                Senses::Odour(odour),
                observers,
            ),
            Sensed::Field { field, offset_s } => {
                let shifted;
                let mut odour = match offset_s {
                    Some(offset_s) => {
                        shifted = PhaseShifted {
                            field: field.as_ref(),
                            offset_s: *offset_s,
                        };
                        Odour::Field(&shifted)
                    }
                    None => Odour::Field(field.as_ref()),
                };
                self.core.advance(
                    &self.arena,
                    None,
                    &self.clocks,
                    &rules,
                    &mut self.body,
                    Senses::Odour(&mut odour),
                    observers,
                )
            }
        })
    }

    /// Answers the tick the episode is paused at: the motion the body holds over the next
    /// control period, or a failure (which ends the trial as `controller_error`). No effect
    /// unless paused at a tick.
    pub fn command(&mut self, answer: Result<Motion, ControllerFailure>) {
        with_recorder(&mut self.recorder, |observers| {
            self.core
                .command(answer, &self.clocks, &mut self.body, observers)
        });
    }

    /// The samples of the tick the episode is paused at, V, oldest first (none at the first
    /// tick, at time 0).
    pub fn observation(&self) -> Observation<'_> {
        self.core.observation(&self.clocks)
    }

    /// What a controller of this trial is told at reset.
    pub fn setup(&self) -> &ControllerSetup {
        &self.setup
    }

    /// The trial's controller stream, as a controller of it is reset with.
    pub fn controller_stream(&self) -> ChaCha8Rng {
        controller_stream(self.controller_seed)
    }

    /// The arena.
    pub fn arena(&self) -> &Arena {
        &self.arena
    }

    /// The clocks (physics, plume, sensor and control steps, time limit).
    pub fn clocks(&self) -> &Clocks {
        &self.clocks
    }

    /// The body.
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// The live plume (None for a body reading a field).
    pub fn plume(&self) -> Option<&Plume> {
        self.plume.as_ref()
    }

    /// What the sensor reads now without sampling it, V: the live sensor's analog output, or
    /// the field's value at the sensor inlet (None only for a live odour without a sensor).
    pub fn sensor_volts(&self) -> Option<f64> {
        match &self.sensed {
            Sensed::Live(Odour::Live { sensor, .. }) => Some(sensor.volts()),
            Sensed::Live(Odour::Field(field)) => {
                let (x, y) = self.body.sensor_position();
                Some(field.volts(self.t_s(), x, y))
            }
            Sensed::Field { field, offset_s } => {
                // A field without a period has no offset, and reads unshifted either way.
                let (x, y) = self.body.sensor_position();
                let shifted = PhaseShifted {
                    field: field.as_ref(),
                    offset_s: offset_s.unwrap_or(0.0),
                };
                Some(shifted.volts(self.t_s(), x, y))
            }
        }
    }

    /// The simulated time, s.
    pub fn t_s(&self) -> f64 {
        self.core.steps() as f64 * self.clocks.dt_s
    }

    /// The length of the body centre's path so far, m.
    pub fn path_length_m(&self) -> f64 {
        self.core.path_length_m()
    }

    /// The pose the body started from.
    pub fn start(&self) -> Pose2 {
        self.start
    }

    /// How the core's run ended, once it has.
    pub fn end(&self) -> Option<&RunEnd> {
        self.core.end()
    }

    /// The rows recorded so far (with [`TrialOptions::record_trajectory`]; else none).
    pub fn trajectory(&self) -> &[TrajectoryRow] {
        self.recorder.as_ref().map_or(&[], |r| &r.rows)
    }

    /// The trial's result once it has ended (its trajectory included when recorded), the same
    /// as [`super::run_valid_trial`]'s for the same answers; None before.
    pub fn result(&self) -> Option<TrialResult> {
        let end = self.core.end()?.clone();
        let mut result =
            TrialResult::from_run(&self.arena, self.start, end, self.trajectory().to_vec());
        result.wheel_factors = self.wheel_factors;
        Some(result)
    }
}

/// Calls `f` with the episode's observers: its trajectory recorder, when it keeps one.
fn with_recorder<T>(
    recorder: &mut Option<TrajectoryRecorder>,
    f: impl FnOnce(&mut [&mut dyn Observer]) -> T,
) -> T {
    match recorder {
        Some(r) => f(&mut [r as &mut dyn Observer]),
        None => f(&mut []),
    }
}

/// What an episode senses, before its streams are made.
enum OwnedChoice {
    Live(Mics5524Params),
    Field(SharedField),
}
