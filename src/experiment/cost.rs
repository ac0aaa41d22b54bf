//! What a command will cost before it starts: an estimate of the CPU time of one trial from the
//! arena's numbers, so absurd work (a billion trials, a day-long trial at the smallest step, a
//! plume of millions of filaments) is refused or announced with its cost instead of started
//! blindly (issue 8).
//!
//! The model is deliberately simple: a trial costs a fixed amount per physics step (rapier, the
//! wheels, the controller) plus an amount per live filament per plume step (advection, growth,
//! the sensor's concentration sum). The two constants were measured with 4 random-controller
//! trials of the shipped `robot-open` arena (409 s simulated at 5 ms steps: 0.35 s CPU with 53
//! live filaments, 2.16 s with the release rate raised 50 times), test profile, one core. They
//! are order-of-magnitude figures: enough to tell a minute from a month.
use crate::arena::Arena;

/// CPU seconds per physics step (rapier + wheels + controller).
pub const PHYSICS_STEP_CPU_S: f64 = 3.5e-6;
/// CPU seconds per live filament per plume step.
pub const FILAMENT_STEP_CPU_S: f64 = 1.0e-8;
/// Total estimated CPU time above which a command is refused.
pub const REFUSE_CPU_HOURS: f64 = 1000.0;
/// Estimated wall time above which a command warns before it starts.
pub const WARN_WALL_HOURS: f64 = 1.0;

pub use crate::plume::expected_live_filaments;

/// Estimated CPU seconds of `duration_s` of simulation in `arena` (the robot's physics and the
/// plume; `with_physics` false for the plume alone).
pub fn simulation_cpu_s(arena: &Arena, duration_s: f64, with_physics: bool) -> f64 {
    let plume_steps = duration_s / arena.steps.plume_s;
    let physics_steps = if with_physics {
        duration_s / arena.steps.physics_s
    } else {
        0.0
    };
    physics_steps * PHYSICS_STEP_CPU_S
        + plume_steps * expected_live_filaments(arena) * FILAMENT_STEP_CPU_S
}

/// Estimated CPU seconds of one full-length trial (to `time_limit_s`).
pub fn trial_cpu_s(arena: &Arena) -> f64 {
    simulation_cpu_s(arena, arena.time_limit_s, true)
}

/// An estimate of the work a command asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Work {
    /// Estimated CPU seconds in all.
    pub cpu_s: f64,
    /// Threads it runs on.
    pub jobs: usize,
}

impl Work {
    /// `trials` full-length trials of `arena` on `jobs` threads.
    pub fn trials(arena: &Arena, trials: u64, jobs: usize) -> Work {
        Work {
            cpu_s: trial_cpu_s(arena) * trials as f64,
            jobs: jobs.max(1),
        }
    }

    /// Estimated wall seconds (perfect scaling over the threads).
    pub fn wall_s(&self) -> f64 {
        self.cpu_s / self.jobs as f64
    }

    /// Refuses work above [`REFUSE_CPU_HOURS`]; returns a warning line above
    /// [`WARN_WALL_HOURS`] of wall time, `None` otherwise. `what` describes the work.
    pub fn check(&self, what: &str) -> Result<Option<String>, String> {
        let cpu_h = self.cpu_s / 3600.0;
        if !cpu_h.is_finite() || cpu_h > REFUSE_CPU_HOURS {
            return Err(format!(
                "{what} would take about {cpu_h:.0} CPU-hours (estimated from the arena's time limit, steps and plume), more than the {REFUSE_CPU_HOURS:.0} this command accepts: ask for less work or split it"
            ));
        }
        let wall_h = self.wall_s() / 3600.0;
        if wall_h > WARN_WALL_HOURS {
            return Ok(Some(format!(
                "warning: {what} will take about {wall_h:.1} hours on {} threads ({cpu_h:.1} CPU-hours, estimated)",
                self.jobs
            )));
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arena() -> Arena {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/arenas/robot-open.toml");
        Arena::load(path).unwrap()
    }

    #[test]
    fn a_shipped_trial_costs_a_fraction_of_a_second() {
        let c = trial_cpu_s(&arena());
        assert!((0.05..3.0).contains(&c), "{c}");
    }

    #[test]
    fn a_normal_batch_passes_silently_and_absurd_work_is_refused() {
        let a = arena();
        assert_eq!(Work::trials(&a, 200, 2).check("200 trials"), Ok(None));
        assert!(Work::trials(&a, 100_000, 2).check("x").unwrap().is_some());
        let e = Work::trials(&a, 1_000_000_000, 2)
            .check("1e9 trials")
            .unwrap_err();
        assert!(e.contains("CPU-hours"), "{e}");
    }

    #[test]
    fn a_turned_field_costs_what_the_unturned_one_does() {
        // The estimate follows the field's diameter, not its bounding box (which a turn grows).
        let a = arena();
        let t = a.turned_about_source(0.6);
        assert!(t.field.width_m() * t.field.height_m() > 1.2 * a.field.area_m2());
        let (ca, ct) = (trial_cpu_s(&a), trial_cpu_s(&t));
        assert!((ca - ct).abs() < 1e-9 * ca, "{ca} against {ct}");
    }

    #[test]
    fn the_smallest_step_and_a_day_long_trial_add_up() {
        let mut a = arena();
        a.steps.physics_s = 1e-4;
        a.steps.plume_s = 1e-4;
        a.steps.sensor_s = 0.1;
        a.steps.control_s = 0.4;
        a.time_limit_s = 86_400.0;
        // One such trial is hours; a thousand of them are refused.
        assert!(trial_cpu_s(&a) > 600.0, "{}", trial_cpu_s(&a));
        assert!(Work::trials(&a, 10_000, 2).check("x").is_err());
    }
}
