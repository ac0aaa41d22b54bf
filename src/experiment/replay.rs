//! What a replay of one trial holds ([`Replay`], `replay.json`): the arena, the body's outline,
//! every sensor sample (pose, volts, controller state), every command, and the plume's filaments
//! a few times a second. Numbers are whole millimetres, milliseconds, millivolts and
//! milliradians, so a 300 s robot trial takes well under 2 MB. `cpt-arena run` writes one as
//! `replay.json`, `batch --record` one per trial in `replays/`; `cpt-arena view` draws them
//! ([`crate::view`]).
use serde::{Deserialize, Serialize};

use super::{BodyChoice, Setup, TrialRun};
use crate::arena::{Arena, Boundary, Obstacle};
use crate::controller::Motion;
use crate::plume::Plume;
use crate::trial::{Observer, Sample};

/// The replay format's name, in every `replay.json`.
pub const REPLAY_FORMAT: &str = "cpt-arena-replay";
/// The replay format's version; a newer one is refused.
pub const REPLAY_VERSION: u32 = 1;
/// The file `run` keeps a trial's replay in.
pub const REPLAY_FILE: &str = "replay.json";
/// Where `batch --record` keeps its trials' replays ([`replay_file_name`]).
pub const REPLAYS_DIR: &str = "replays";

/// The file name of trial `index`'s replay in [`REPLAYS_DIR`].
pub fn replay_file_name(index: u64) -> String {
    format!("trial-{index:06}.json")
}

/// How often the plume's filaments are kept, s (4 snapshots per second).
pub const SNAPSHOT_PERIOD_S: f64 = 0.25;

/// One trial, as a replay page draws it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    /// Always [`REPLAY_FORMAT`].
    pub format: String,
    /// [`REPLAY_VERSION`].
    pub version: u32,
    /// The arena's geometry.
    pub arena: ArenaShape,
    /// The body's outline and sensor.
    pub body: BodyShape,
    /// Which trial, and how it ended.
    pub trial: TrialInfo,
    /// The controller's state labels; `samples.state` and `commands.state` index into it.
    pub states: Vec<String>,
    /// One entry per sensor sample.
    pub samples: Samples,
    /// One entry per controller tick.
    pub commands: Commands,
    /// The plume's filaments every [`SNAPSHOT_PERIOD_S`] (none for a recorded odour).
    pub plume: PlumeFrames,
}

impl Replay {
    /// Checks that the columns agree: every column of `samples` as long as its `t_ms`, the
    /// same for `commands`, one plume frame per plume time, and every state index naming a
    /// label of `states`. A replay that fails would be drawn from values that do not exist.
    pub fn check(&self) -> Result<(), String> {
        let s = &self.samples;
        let n = s.t_ms.len();
        for (name, len) in [
            ("x_mm", s.x_mm.len()),
            ("y_mm", s.y_mm.len()),
            ("heading_mrad", s.heading_mrad.len()),
            ("mv", s.mv.len()),
            ("state", s.state.len()),
        ] {
            if len != n {
                return Err(format!(
                    "samples.{name} has {len} values, samples.t_ms {n}: every column needs one per sample"
                ));
            }
        }
        let c = &self.commands;
        let m = c.t_ms.len();
        for (name, len) in [
            ("vx_mmps", c.vx_mmps.len()),
            ("vy_mmps", c.vy_mmps.len()),
            ("wz_mradps", c.wz_mradps.len()),
            ("state", c.state.len()),
        ] {
            if len != m {
                return Err(format!(
                    "commands.{name} has {len} values, commands.t_ms {m}: every column needs one per tick"
                ));
            }
        }
        if self.plume.frames.len() != self.plume.t_ms.len() {
            return Err(format!(
                "plume.frames has {} frames, plume.t_ms {} times",
                self.plume.frames.len(),
                self.plume.t_ms.len()
            ));
        }
        let labels = self.states.len();
        if let Some(&bad) = s
            .state
            .iter()
            .chain(&c.state)
            .find(|&&k| k as usize >= labels)
        {
            return Err(format!(
                "a state index {bad} names no label ({labels} in `states`)"
            ));
        }
        Ok(())
    }
}

/// The arena as drawn: field, boundary, source, success circle, obstacles, fan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArenaShape {
    /// The arena's name.
    pub name: String,
    /// x_min, x_max, y_min, y_max, m.
    pub field_m: [f64; 4],
    /// The outline of a turned or polygon field (counter-clockwise, m); absent for the
    /// axis-aligned rectangle `field_m`, which is then the bounding box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon_m: Option<Vec<[f64; 2]>>,
    /// `walls` or `open`.
    pub boundary: Boundary,
    /// The source, m.
    pub source_m: [f64; 2],
    /// Success radius, m.
    pub success_radius_m: f64,
    /// Where the fan blows to, rad.
    pub wind_direction_rad: f64,
    /// The obstacles, as in the arena file.
    pub obstacles: Vec<Obstacle>,
    /// The time limit, s.
    pub time_limit_s: f64,
}

impl ArenaShape {
    /// The shape of `arena`.
    pub fn of(arena: &Arena) -> ArenaShape {
        let f = &arena.field;
        ArenaShape {
            name: arena.name.clone(),
            field_m: [f.x_min_m, f.x_max_m, f.y_min_m, f.y_max_m],
            polygon_m: f.polygon_m.clone(),
            boundary: f.boundary,
            source_m: [arena.source.x_m, arena.source.y_m],
            success_radius_m: arena.success_radius_m,
            wind_direction_rad: arena.wind.direction_rad,
            obstacles: arena.obstacles.clone(),
            time_limit_s: arena.time_limit_s,
        }
    }
}

/// The body in its own frame (x forward, y left), mm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyShape {
    /// The footprint polygon (the robot's convex hull), empty for the point agent.
    pub footprint_mm: Vec<[i32; 2]>,
    /// The point agent's radius (0 for the robot).
    pub radius_mm: i32,
    /// The sensor inlet.
    pub sensor_mm: [i32; 2],
}

impl BodyShape {
    /// The body of `setup`.
    pub fn of(setup: &Setup) -> BodyShape {
        match &setup.body {
            BodyChoice::Robot(r) => BodyShape {
                footprint_mm: r.geometry.footprint_m.iter().map(|p| mm2(*p)).collect(),
                radius_mm: 0,
                sensor_mm: mm2(r.geometry.sensor_m),
            },
            BodyChoice::Point(a) => BodyShape {
                footprint_mm: Vec::new(),
                radius_mm: mm(a.body_radius_m),
                sensor_mm: [mm(a.sensor_ahead_m), 0],
            },
        }
    }
}

/// Which trial a replay shows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialInfo {
    /// The controller's name.
    pub controller: String,
    /// The trial's index in its experiment.
    pub index: u64,
    /// The master seed.
    pub master_seed: u64,
    /// The environment seed.
    pub environment_seed: u64,
    /// How it ended (`success`, `left_field`, ...).
    pub outcome: String,
    /// When it ended, s.
    pub end_time_s: f64,
    /// When it reached the source, s (successes only).
    pub time_to_source_s: Option<f64>,
}

/// The sensor samples, as parallel columns.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Samples {
    /// Time, ms.
    pub t_ms: Vec<i64>,
    /// x, mm.
    pub x_mm: Vec<i32>,
    /// y, mm.
    pub y_mm: Vec<i32>,
    /// Heading, mrad.
    pub heading_mrad: Vec<i32>,
    /// The ADC reading, mV.
    pub mv: Vec<i32>,
    /// Index into [`Replay::states`].
    pub state: Vec<u16>,
}

/// The controller's commands (body frame), as parallel columns.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Commands {
    /// Time of the tick, ms.
    pub t_ms: Vec<i64>,
    /// Forward velocity, mm/s.
    pub vx_mmps: Vec<i32>,
    /// Leftward velocity, mm/s.
    pub vy_mmps: Vec<i32>,
    /// Yaw rate, mrad/s.
    pub wz_mradps: Vec<i32>,
    /// Index into [`Replay::states`].
    pub state: Vec<u16>,
}

/// Filament snapshots.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlumeFrames {
    /// Amount carried by one filament, ppm m^3 (its peak is amount / ((2 pi)^1.5 sigma^3)).
    pub amount_ppm_m3: f64,
    /// Time of each snapshot, ms.
    pub t_ms: Vec<i64>,
    /// Per snapshot, the live filaments flattened as x, y, sigma (mm; sigma at least 1).
    pub frames: Vec<Vec<i32>>,
}

fn mm(v_m: f64) -> i32 {
    (v_m * 1000.0).round() as i32
}

fn mm2(p: [f64; 2]) -> [i32; 2] {
    [mm(p[0]), mm(p[1])]
}

/// An [`Observer`] that keeps what a [`Replay`] needs. Pass it to [`Setup::run_observed`],
/// then call [`ReplayRecorder::finish`].
#[derive(Debug, Default)]
pub struct ReplayRecorder {
    states: Vec<&'static str>,
    samples: Samples,
    commands: Commands,
    plume: PlumeFrames,
    next_snapshot_s: f64,
}

impl ReplayRecorder {
    fn state(&mut self, label: &'static str) -> u16 {
        let at = match self.states.iter().position(|s| *s == label) {
            Some(i) => i,
            None => {
                self.states.push(label);
                self.states.len() - 1
            }
        };
        at as u16
    }

    /// The replay of `run`, trial of `setup` under master seed `master`.
    pub fn finish(self, setup: &Setup, master: u64, run: &TrialRun) -> Replay {
        let r = &run.record;
        Replay {
            format: REPLAY_FORMAT.into(),
            version: REPLAY_VERSION,
            arena: ArenaShape::of(&setup.arena),
            body: BodyShape::of(setup),
            trial: TrialInfo {
                controller: setup.inputs.controller.clone(),
                index: r.index,
                master_seed: master,
                environment_seed: r.seeds.environment,
                outcome: r.outcome.as_str().into(),
                end_time_s: r.end_time_s,
                time_to_source_s: r.time_to_source_s,
            },
            states: self.states.iter().map(|s| s.to_string()).collect(),
            samples: self.samples,
            commands: self.commands,
            plume: self.plume,
        }
    }
}

fn ms(t_s: f64) -> i64 {
    (t_s * 1000.0).round() as i64
}

impl Observer for ReplayRecorder {
    fn on_plume(&mut self, t_s: f64, _dt_s: f64, plume: &Plume) {
        if t_s + 1e-9 < self.next_snapshot_s {
            return;
        }
        self.next_snapshot_s += SNAPSHOT_PERIOD_S;
        self.plume.amount_ppm_m3 = plume.amount_per_filament();
        let f = plume.filaments();
        let mut frame = Vec::with_capacity(3 * f.x_m.len());
        for i in 0..f.x_m.len() {
            frame.extend([mm(f.x_m[i]), mm(f.y_m[i]), mm(f.r2_m2[i].sqrt()).max(1)]);
        }
        self.plume.t_ms.push(ms(t_s));
        self.plume.frames.push(frame);
    }

    fn on_sample(&mut self, s: &Sample) {
        let state = self.state(s.state);
        let v = &mut self.samples;
        v.t_ms.push(ms(s.t_s));
        v.x_mm.push(mm(s.pose.x_m));
        v.y_mm.push(mm(s.pose.y_m));
        v.heading_mrad.push(mm(s.pose.heading_rad));
        v.mv.push(mm(s.volts));
        v.state.push(state);
    }

    fn on_command(&mut self, t_s: f64, motion: &Motion) {
        let state = self.state(motion.state);
        let c = &mut self.commands;
        let v = motion.velocity;
        c.t_ms.push(ms(t_s));
        c.vx_mmps.push(mm(v.vx_mps));
        c.vy_mmps.push(mm(v.vy_mps));
        c.wz_mradps.push(mm(v.wz_radps));
        c.state.push(state);
    }
}

/// Runs trial `index` of `setup` under master seed `master` with its trajectory and returns the
/// run with its replay.
///
/// # Errors
/// A trial that cannot start.
pub fn record_trial(
    setup: &Setup,
    master: u64,
    index: u64,
) -> Result<(TrialRun, Replay), crate::trial::TrialError> {
    record_trial_with(setup, None, master, index)
}

/// [`record_trial`] on the caller's controller when given (see [`Setup::run_with`]), else a
/// fresh one.
///
/// # Errors
/// A trial that cannot start.
pub fn record_trial_with(
    setup: &Setup,
    controller: Option<&mut dyn crate::controller::Controller>,
    master: u64,
    index: u64,
) -> Result<(TrialRun, Replay), crate::trial::TrialError> {
    let mut recorder = ReplayRecorder::default();
    let run = match controller {
        Some(c) => setup.run_with(c, master, index, true, &mut [&mut recorder])?,
        None => setup.run_observed(master, index, true, &mut [&mut recorder])?,
    };
    let replay = recorder.finish(setup, master, &run);
    Ok((run, replay))
}

/// A replay as compact JSON.
pub fn replay_json(replay: &Replay) -> String {
    serde_json::to_string(replay).expect("serialisable")
}

#[cfg(test)]
pub(crate) mod tests {
    use std::path::Path;

    use super::*;
    use crate::controller::{Controller, ControllerSetup, Motion, Observation};
    use crate::experiment::ControllerKind;

    /// A controller that never moves, so its trial lasts the whole 300 s time limit.
    struct StandStill;

    impl Controller for StandStill {
        fn name(&self) -> &str {
            "stand-still"
        }
        fn reset(&mut self, _setup: &ControllerSetup, _rng: rand_chacha::ChaCha8Rng) {}
        fn tick(&mut self, _observation: &Observation<'_>) -> Motion {
            Motion::stop("still")
        }
    }

    fn root() -> &'static Path {
        Path::new(env!("CARGO_MANIFEST_DIR"))
    }

    /// A setup in `arena` (relative to the crate) whose robot never moves.
    pub(crate) fn stand_still_setup(arena: &str) -> Setup {
        Setup::builder(&root().join(arena))
            .robot(&root().join("robots/mecanum.urdf"))
            .custom("stand-still", || Box::new(StandStill))
            .build()
            .unwrap()
    }

    #[test]
    fn a_300_s_robot_trial_replays_in_under_2_mb() {
        for arena in ["arenas/robot-open.toml", "arenas/robot-obstacle.toml"] {
            let setup = stand_still_setup(arena);
            let (run, replay) = record_trial(&setup, 1, 0).unwrap();
            assert_eq!(
                run.record.end_time_s, 300.0,
                "{arena}: the whole time limit"
            );
            // Four snapshots a second, one sample each 0.1 s, one command each 0.4 s.
            assert!((1199..=1202).contains(&replay.plume.t_ms.len()), "{arena}");
            assert!(
                (2999..=3002).contains(&replay.samples.t_ms.len()),
                "{arena}"
            );
            assert!((749..=752).contains(&replay.commands.t_ms.len()), "{arena}");
            let json = replay_json(&replay);
            // 0.55 MB for either arena when this was written.
            eprintln!("{arena}: replay.json {} bytes", json.len());
            assert!(json.len() < 2_000_000, "{arena}: {} bytes", json.len());
            let back: Replay = serde_json::from_str(&json).unwrap();
            assert_eq!(back, replay);
        }
    }

    #[test]
    fn a_replay_is_the_trial_and_observing_does_not_change_it() {
        let setup = Setup::builder(&root().join("arenas/robot-open.toml"))
            .robot(&root().join("robots/mecanum.urdf"))
            .controller(ControllerKind::Pmoth)
            .build()
            .unwrap();
        let plain = setup.run(3, 2, true).unwrap();
        let (run, replay) = record_trial(&setup, 3, 2).unwrap();
        assert_eq!(run, plain);
        assert_eq!(replay.samples.t_ms.len(), plain.result.trajectory.len());
        let last = plain.result.trajectory.last().unwrap();
        assert_eq!(
            *replay.samples.x_mm.last().unwrap(),
            (last.x_m * 1e3).round() as i32
        );
        assert_eq!(replay.trial.outcome, plain.record.outcome.as_str());
        assert!(replay.states.iter().any(|s| s == "search"));
        assert!(!replay.plume.frames.is_empty());
    }
}
