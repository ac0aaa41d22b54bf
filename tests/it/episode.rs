//! A trial stepped from outside (`Setup::episode`): answering every tick with the setup's own
//! controller, reset on the episode's set-up and stream, gives that controller's trial exactly,
//! for the robot and for the point agent, with the live plume and with a recorded odour.
use std::path::PathBuf;
use std::sync::Arc;

use cpt_arena::experiment::{BodySpec, ControllerKind, OdourInput, Setup};
use cpt_arena::trial::{Episode, OdourField, Outcome, Pause, PointAgent, TrialResult};
use cpt_arena::util::InputFile;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Steps `episode` to its end, every tick answered by a fresh controller of `setup`.
fn answer_with_own_controller(setup: &Setup, episode: &mut Episode) -> (TrialResult, u64) {
    let mut controller = setup.make_controller();
    controller.reset(episode.setup(), episode.controller_stream());
    let mut ticks = 0;
    loop {
        match episode.advance() {
            Pause::Tick => {
                ticks += 1;
                let answer = controller.try_tick(&episode.observation());
                episode.command(answer);
            }
            Pause::End(_) => return (episode.result().expect("ended"), ticks),
        }
    }
}

fn robot_setup(arena: &str, controller: ControllerKind) -> Setup {
    Setup::builder(&root().join("arenas").join(arena))
        .robot(&root().join("robots/mecanum.urdf"))
        .controller(controller)
        .build()
        .unwrap()
}

#[test]
fn a_robot_episode_answered_by_its_controller_is_that_controllers_trial() {
    for (arena, kind) in [
        ("robot-open.toml", ControllerKind::Pmoth),
        ("robot-obstacle.toml", ControllerKind::Random),
        ("robot-open-turned30.toml", ControllerKind::Casting),
    ] {
        let setup = robot_setup(arena, kind);
        for index in 0..2 {
            let trial = setup.run(7, index, true).unwrap();
            let mut episode = setup.episode(7, index, true).unwrap();
            let (result, ticks) = answer_with_own_controller(&setup, &mut episode);
            assert_eq!(result, trial.result, "{arena} {kind:?} trial {index}");
            assert_eq!(setup.record_of(7, index, &result), trial.record);
            // One tick per control period, the first at time 0 (the 0.4 s robot).
            let expected = (trial.result.end_time_s / 0.4).floor() as u64 + 1;
            assert!(
                ticks == expected || ticks + 1 == expected,
                "{ticks} ticks in {} s",
                trial.result.end_time_s
            );
        }
    }
}

#[test]
fn a_point_agent_episode_is_its_trial_with_the_live_plume_and_a_recorded_odour() {
    let arena = root().join("arenas/tunnel-open.toml");
    let setup = Setup::builder(&arena)
        .body(BodySpec::Point(PointAgent::default()))
        .controller(ControllerKind::Pmoth)
        .build()
        .unwrap();
    let trial = setup.run(3, 1, true).unwrap();
    let mut episode = setup.episode(3, 1, true).unwrap();
    assert_eq!(
        answer_with_own_controller(&setup, &mut episode).0,
        trial.result
    );

    // A recorded odour with a period: the episode replays it from the trial's own moment, as
    // the trial does.
    let input = OdourInput {
        mode: "replay".into(),
        record: InputFile::hash(&arena).unwrap(),
    };
    let setup = setup.with_odour(Arc::new(Pulsing), input).unwrap();
    for index in 0..3 {
        let trial = setup.run(5, index, true).unwrap();
        let mut episode = setup.episode(5, index, true).unwrap();
        assert!(episode.plume().is_none(), "a recorded odour runs no plume");
        assert_eq!(
            answer_with_own_controller(&setup, &mut episode).0,
            trial.result
        );
    }
}

/// A field that pulses every 3 s, strongest along the tunnel's centre line.
struct Pulsing;

impl OdourField for Pulsing {
    fn volts(&self, t_s: f64, _x_m: f64, y_m: f64) -> f64 {
        let pulse = (std::f64::consts::TAU * t_s / 3.0).sin().max(0.0);
        0.2 + 0.8 * pulse * (-(y_m / 0.05).powi(2)).exp()
    }
    fn period_s(&self) -> Option<f64> {
        Some(3.0)
    }
}

#[test]
fn an_ended_episode_stays_ended_and_ignores_commands() {
    let setup = robot_setup("robot-open.toml", ControllerKind::Upwind);
    let mut episode = setup.episode(1, 0, false).unwrap();
    let (result, _) = answer_with_own_controller(&setup, &mut episode);
    let end = episode.end().cloned().unwrap();
    episode.command(Ok(cpt_arena::controller::Motion::stop("late")));
    assert_eq!(episode.advance(), Pause::End(end));
    assert_eq!(episode.result().unwrap(), result);
    assert!(episode.trajectory().is_empty(), "no rows without recording");
    assert_ne!(result.outcome, Outcome::NumericalError);
}
