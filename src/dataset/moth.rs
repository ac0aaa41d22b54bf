//! The synthetic silkworm moth (docs/MODELS.md 8.2 and 9) and one wind-tunnel trial with it.
//!
//! The moth is grounded in what walking male *Bombyx mori* do (every parameter of
//! [`MothParams`] names its source):
//! - it samples air by wing fanning from the sector of about +-60 degrees ahead (Sci. Rep.
//!   2024), so the wind's odour reaches its antennae while it faces upwind: its hits come
//!   while facing upwind, and its surges, straight ahead, carry it upwind;
//! - a hit, a rising edge of one antenna's intercepted ppm through the moth's threshold,
//!   reaches the behaviour `reaction_delay_s` later [paper 4.3 (A): 0.3 s] and starts a surge
//!   steered toward that antenna's side (Takasaki et al. 2012);
//! - turning is triggered by the stimulus ending (Takasaki et al. 2012): the surge lasts while
//!   the stimulus does, and `surge_s` after;
//! - then zigzag and loop (Kanzaki et al. 1992; [`PMothMachine`]), walking slowly while it
//!   turns, so its mean speed is the paper's "around 11 mm/s";
//! - each moth draws its own speeds, turn rates, durations and threshold
//!   ([`MothParams::draw`]).
//!
//! The moth's body is the core's [`PointBody`]: it slides along the tunnel's walls and never
//! enters an obstacle. The camera records it at 15 Hz \[paper] together with the array's
//! voltages.
use std::collections::VecDeque;

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::DatasetError;
use super::recording::Recording;
use crate::arena::Arena;
use crate::controller::{PMothMachine, PMothParams, PMothPhase};
use crate::motion::{BodyVelocity, Pose2};
use crate::plume::Plume;
use crate::seeds::{self, MothTrialSeeds};
use crate::sensor::SensorArray;
use crate::trial::{
    Behaviour, Body, Clocks, Driver, Observer, Outcome, PointBody, Rules, RunEnd, SuccessCheck,
    run_agent,
};

/// One moth's body, senses and behaviour (SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MothParams {
    /// Surge duration after a hit, or after the stimulus ends when it lasts longer, s [lit:
    /// 0.5, paper 4.3 (B): straight walking "for less than 0.5 s" after a stimulation].
    pub surge_s: f64,
    /// Surge speed, m/s [lit: 0.026].
    pub surge_speed_mps: f64,
    /// Turn rate toward the hit side while surging, rad/s [ours: 0.3].
    pub surge_curve_radps: f64,
    /// Pivot-turn rate of zigzag and loop, rad/s [lit: about 1].
    pub turn_rate_radps: f64,
    /// Pivot-turn durations of the zigzag, s [lit: 1.2, 1.9, 2.1].
    pub zigzag_s: [f64; 3],
    /// Walking speed while turning (zigzag and loop), m/s. P-Moth pivots on the spot
    /// (docs/MODELS.md 9); a walking silkworm moth keeps moving while it turns (Kanzaki et al. 1992
    /// draw its zigzag and loops as walked curves) [ours: 0.004, chosen so that the mean speed
    /// over a trial matches the paper's "around 11 mm/s" (paper 4.3 (C)); measured with the
    /// fanned sector: 10.3 mm/s over 200 trials, `dataset synth --moths 100 --seed 7`].
    pub turning_speed_mps: f64,
    /// Half-angle of the sector ahead from which wing fanning draws air to the antennae, rad
    /// [lit: about 60 degrees, Sci. Rep. 2024, doi 10.1038/s41598-024-67966-y].
    pub fanning_half_angle_rad: f64,
    /// Interception of odour that the wind brings from outside the fanned sector, relative to
    /// odour from inside it. [lit: 0, the sampling volume is the sector: "if it detects
    /// pheromones during fanning, the pheromone can be concluded to originate from the
    /// direction the head is pointing" (Sci. Rep. 2024); fanning raises interception by at
    /// least an order of magnitude over still air (Loudon and Koehl 2000, J. Exp. Biol.
    /// 203:2977), so 0.1 is the largest value the sources allow. Measured: at 0.1 the tunnel's
    /// puffs, 10-100 times the hit threshold, still hit a moth facing any way, and the odour
    /// explains none of the training displacement (README, "The synthetic moth")]
    pub unfanned_interception: f64,
    /// Distance from the body centre to the head, m [ours: 0.01; a silkworm moth is 2-2.5 cm].
    pub head_offset_m: f64,
    /// Antenna length from the head, m [ours: about 6 mm].
    pub antenna_length_m: f64,
    /// Angle of each antenna from the heading, rad [ours: 0.6].
    pub antenna_angle_rad: f64,
    /// A hit is a rise of one antenna's intercepted concentration through this level, ppm
    /// [ours: 5; the MiCS5524 starts to respond at 4.2 ppm (Rs/R0 = 1.8 C^-0.41 < 1), and the
    /// paper found that antenna (EAG) and sensor detect the same puffs (paper 3.4, figure 6c)].
    pub hit_threshold_ppm: f64,
    /// Time from a hit to the response, s [paper: 0.3, Kanzaki].
    pub reaction_delay_s: f64,
    /// Body radius kept clear of walls and obstacles, m [ours: 0.005].
    pub body_radius_m: f64,
    /// Random heading drift while walking, rad per square-root second: each step of `dt` turns
    /// the heading by `sigma sqrt(dt) N(0, 1)` (no animal walks a perfectly straight line)
    /// [ours: 0.8, chosen against the real moths' own success, the paper's 80 % (16/20); with
    /// the fanned sector the synthetic moths succeed in 172/200 = 86 % (81-90 %, seed 7)].
    pub heading_noise_rad_per_sqrt_s: f64,
}

impl Default for MothParams {
    fn default() -> Self {
        let p = PMothParams::default();
        MothParams {
            surge_s: p.surge_s,
            surge_speed_mps: p.surge_speed_mps,
            surge_curve_radps: p.surge_curve_radps,
            turn_rate_radps: p.turn_rate_radps,
            zigzag_s: p.zigzag_s,
            turning_speed_mps: 0.004,
            fanning_half_angle_rad: std::f64::consts::FRAC_PI_3,
            unfanned_interception: 0.0,
            head_offset_m: 0.01,
            antenna_length_m: 0.006,
            antenna_angle_rad: 0.6,
            hit_threshold_ppm: 5.0,
            reaction_delay_s: 0.3,
            body_radius_m: 0.005,
            heading_noise_rad_per_sqrt_s: 0.8,
        }
    }
}

/// Per-moth variability: each listed quantity is multiplied by `exp(sd * N(0, 1))`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MothVariability {
    /// Log-normal spread of speeds, turn rates and durations [ours: 0.15, about 15 %].
    pub behaviour_sd: f64,
    /// Log-normal spread of the hit threshold (sensitivity) [ours: 0.5].
    pub threshold_sd: f64,
}

impl Default for MothVariability {
    fn default() -> Self {
        MothVariability {
            behaviour_sd: 0.15,
            threshold_sd: 0.5,
        }
    }
}

impl MothParams {
    /// A moth drawn around `self` with `var`, from `rng` (the moth's own seed).
    pub fn draw(&self, var: &MothVariability, rng: &mut ChaCha8Rng) -> MothParams {
        let mut f = |sd: f64| {
            let z: f64 = StandardNormal.sample(rng);
            (sd * z).exp()
        };
        let b = var.behaviour_sd;
        let mut m = self.clone();
        m.surge_s *= f(b);
        m.surge_speed_mps *= f(b);
        m.surge_curve_radps *= f(b);
        m.turning_speed_mps *= f(b);
        m.turn_rate_radps *= f(b);
        for z in &mut m.zigzag_s {
            *z *= f(b);
        }
        m.hit_threshold_ppm *= f(var.threshold_sd);
        m
    }

    /// The behaviour's parameters (hit detection is the moth's own, on ppm).
    pub fn pmoth(&self) -> PMothParams {
        PMothParams {
            surge_s: self.surge_s,
            surge_speed_mps: self.surge_speed_mps,
            surge_curve_radps: self.surge_curve_radps,
            turn_rate_radps: self.turn_rate_radps,
            zigzag_s: self.zigzag_s,
            ..PMothParams::default()
        }
    }

    /// Checks every value; `(field, problem)` on failure.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let mut all = vec![
            ("surge_s", self.surge_s),
            ("surge_speed_mps", self.surge_speed_mps),
            ("turn_rate_radps", self.turn_rate_radps),
            ("antenna_length_m", self.antenna_length_m),
            ("hit_threshold_ppm", self.hit_threshold_ppm),
            ("body_radius_m", self.body_radius_m),
        ];
        all.extend(self.zigzag_s.iter().map(|&z| ("zigzag_s", z)));
        for (name, v) in all {
            if !(v.is_finite() && v > 0.0) {
                return Err((name.into(), format!("must be positive, got {v}")));
            }
        }
        for (name, v) in [
            ("surge_curve_radps", self.surge_curve_radps),
            ("turning_speed_mps", self.turning_speed_mps),
            ("fanning_half_angle_rad", self.fanning_half_angle_rad),
            ("unfanned_interception", self.unfanned_interception),
            ("head_offset_m", self.head_offset_m),
            ("antenna_angle_rad", self.antenna_angle_rad),
            ("reaction_delay_s", self.reaction_delay_s),
            (
                "heading_noise_rad_per_sqrt_s",
                self.heading_noise_rad_per_sqrt_s,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((name.into(), format!("must be finite and >= 0, got {v}")));
            }
        }
        for (name, v, max) in [
            (
                "fanning_half_angle_rad",
                self.fanning_half_angle_rad,
                std::f64::consts::PI,
            ),
            ("unfanned_interception", self.unfanned_interception, 1.0),
        ] {
            if v > max {
                return Err((name.into(), format!("must be at most {max}, got {v}")));
            }
        }
        Ok(())
    }
}

/// What one moth trial produced: how the stepping core's run ended, as for every trial of the
/// crate, with the tunnel's recording and the moth's own counts.
#[derive(Debug, Clone)]
pub struct MothTrial {
    /// The camera's frames and the sensor array's voltages.
    pub recording: Recording,
    /// How the run ended: success (within the arena's success radius at a camera frame) or
    /// the time limit, its end time and the length walked (every step, not only the frames).
    pub end: RunEnd,
    /// Hits (rising edges on either antenna).
    pub hits: u64,
    /// Time of the first hit, s (the behaviour answers `reaction_delay_s` later).
    pub first_hit_s: Option<f64>,
    /// The start pose used.
    pub start: Pose2,
}

impl MothTrial {
    /// The moth came within the arena's success radius at a camera frame.
    pub fn success(&self) -> bool {
        self.end.outcome == Outcome::Success
    }

    /// Path length over trial time, m/s.
    pub fn mean_speed_mps(&self) -> f64 {
        if self.end.end_time_s > 0.0 {
            self.end.path_length_m / self.end.end_time_s
        } else {
            0.0
        }
    }
}

/// Camera rate [paper: 15 Hz].
pub const CAMERA_HZ: f64 = 15.0;
/// Spread of the moth's start heading around the arena's, rad [ours: a moth placed by hand].
pub const START_HEADING_SD_RAD: f64 = 0.3;

/// One trial in `arena` (which must have a sensor array): the moth starts at the arena's first
/// start pose, the trial ends at success (within `success_radius_m`, judged at the camera's
/// frames) or at the time limit. It runs through the stepping core ([`crate::trial::run_agent`]):
/// the moth is a [`PointBody`] driven by its own [`Behaviour`], and the camera with the
/// sensor array is an [`Observer`]. The moth moves on the physics clock and senses on the
/// plume clock (equal in the shipped tunnels).
pub fn run_trial(
    arena: &Arena,
    moth: &MothParams,
    seeds: MothTrialSeeds,
) -> Result<MothTrial, DatasetError> {
    let array_cfg = DatasetError::require_array(arena)?;
    let mut plume = Plume::new(arena, seeds::purpose_stream(seeds.plume));
    let mut camera = Camera {
        array: SensorArray::new(array_cfg, seeds::purpose_stream(seeds.array)),
        recording: Recording::new(array_cfg.len()),
    };
    let mut moth_rng = seeds::purpose_stream(seeds.moth);
    let start0 = arena.starts[0];
    let z: f64 = StandardNormal.sample(&mut moth_rng);
    let start = Pose2 {
        heading_rad: start0.heading_rad + START_HEADING_SD_RAD * z,
        ..start0
    };
    let mut body = Body::Point(
        PointBody::new(start, moth.body_radius_m)
            .with_heading_noise(moth.heading_noise_rad_per_sqrt_s, moth_rng),
    );
    let mut behaviour = MothBehaviour::new(moth);
    let rules = Rules {
        success: SuccessCheck::AtCameraFrames,
        camera_hz: Some(CAMERA_HZ),
    };
    let end = run_agent(
        arena,
        Some(&mut plume),
        &Clocks::of_arena(arena),
        &rules,
        &mut body,
        Driver::Behaviour(&mut behaviour),
        &mut [&mut camera],
    );
    Ok(MothTrial {
        recording: camera.recording,
        end,
        hits: behaviour.hits,
        first_hit_s: behaviour.first_hit_s,
        start,
    })
}

/// The tunnel's camera [paper: 15 Hz] with the floor array: every frame records the moth's pose
/// beside the array's latest voltages.
struct Camera {
    array: SensorArray,
    recording: Recording,
}

impl Observer for Camera {
    fn on_plume(&mut self, _t_s: f64, dt_s: f64, plume: &Plume) {
        self.array.step(dt_s, plume);
    }

    fn on_frame(&mut self, frame: u64, t_s: f64, pose: Pose2) {
        // heading wrapped to (-pi, pi] for the file
        let th = pose.heading_rad;
        let heading = th.sin().atan2(th.cos());
        self.recording.push(
            frame,
            t_s,
            (pose.x_m, pose.y_m, heading),
            self.array.volts(),
        );
    }
}

/// The moth's senses and behaviour.
///
/// - **Senses**: two antennae read the plume's ppm. Wing fanning draws air to them from the
///   sector of `+-fanning_half_angle_rad` ahead, so odour that the local wind brings from
///   within that sector is intercepted fully, odour from elsewhere at `unfanned_interception`
///   of it: hits mostly come while the moth faces upwind.
/// - **A hit** is a rising edge of one antenna's intercepted ppm through the moth's threshold
///   (re-armed below half of it), on that antenna's side. It reaches the behaviour
///   `reaction_delay_s` later [paper 4.3 (A)] and starts a surge (Kanzaki et al. 1992) toward
///   that side (Takasaki et al. 2012: bilateral input steers the surge).
/// - **Stimulus ending triggers turning** (Takasaki et al. 2012: turning is suppressed while
///   the stimulus lasts): while an antenna stays above the re-arm level (seen with the same
///   delay), the surge goes on; it ends `surge_s` after the stimulus does.
/// - Then zigzag and loop (Kanzaki et al. 1992), walking at `turning_speed_mps` while turning.
struct MothBehaviour<'a> {
    moth: &'a MothParams,
    machine: PMothMachine,
    armed: [bool; 2],
    /// (due time, side) of hits on their way to the behaviour.
    pending: VecDeque<(f64, f64)>,
    /// (due time, stimulated) of the stimulus's state on its way to the behaviour.
    stimulus: VecDeque<(f64, bool)>,
    /// The side of the last hit that reached the behaviour.
    side: f64,
    ppm: [f64; 2],
    /// The fraction of the odour at the antennae that fanning lets them intercept.
    interception: f64,
    hits: u64,
    first_hit_s: Option<f64>,
}

impl<'a> MothBehaviour<'a> {
    fn new(moth: &'a MothParams) -> Self {
        MothBehaviour {
            moth,
            machine: PMothMachine::new(moth.pmoth()),
            armed: [true, true],
            pending: VecDeque::new(),
            stimulus: VecDeque::new(),
            side: 1.0,
            ppm: [0.0; 2],
            interception: 1.0,
            hits: 0,
            first_hit_s: None,
        }
    }
}

/// `a` wrapped to (-pi, pi].
fn wrap_rad(a: f64) -> f64 {
    a.sin().atan2(a.cos())
}

impl Behaviour for MothBehaviour<'_> {
    fn sense(&mut self, _t_s: f64, pose: Pose2, plume: &Plume) {
        let moth = self.moth;
        let (x, y, th) = (pose.x_m, pose.y_m, pose.heading_rad);
        // antennae: left (+angle) and right (-angle) of the heading, ahead of the head
        let (hx, hy) = (
            x + moth.head_offset_m * th.cos(),
            y + moth.head_offset_m * th.sin(),
        );
        let tips = [
            (
                hx + moth.antenna_length_m * (th + moth.antenna_angle_rad).cos(),
                hy + moth.antenna_length_m * (th + moth.antenna_angle_rad).sin(),
            ),
            (
                hx + moth.antenna_length_m * (th - moth.antenna_angle_rad).cos(),
                hy + moth.antenna_length_m * (th - moth.antenna_angle_rad).sin(),
            ),
        ];
        plume.concentrations_ppm(&tips, &mut self.ppm);
        // where the air at the head comes from: against the local wind
        let (u, v) = plume.wind().velocity(hx, hy);
        self.interception = if u.hypot(v) > 0.0
            && wrap_rad(th - (-v).atan2(-u)).abs() <= moth.fanning_half_angle_rad
        {
            1.0
        } else {
            moth.unfanned_interception
        };
    }

    fn command(&mut self, t: f64, dt: f64) -> BodyVelocity {
        let moth = self.moth;
        let ppm = self.ppm.map(|c| c * self.interception);
        let mut edge = [false, false];
        for k in 0..2 {
            if self.armed[k] && ppm[k] >= moth.hit_threshold_ppm {
                self.armed[k] = false;
                edge[k] = true;
            } else if !self.armed[k] && ppm[k] < 0.5 * moth.hit_threshold_ppm {
                self.armed[k] = true;
            }
        }
        let due = t + moth.reaction_delay_s;
        if edge[0] || edge[1] {
            self.hits += 1;
            self.first_hit_s.get_or_insert(t);
            let side = match edge {
                [true, false] => 1.0,
                [false, true] => -1.0,
                _ if ppm[0] >= ppm[1] => 1.0,
                _ => -1.0,
            };
            self.pending.push_back((due, side));
        }
        let stimulated = !(self.armed[0] && self.armed[1]);
        if self.stimulus.back().is_none_or(|&(_, s)| s != stimulated) {
            self.stimulus.push_back((due, stimulated));
        }
        while let Some(&(at, side)) = self.pending.front() {
            if at > t + 1e-9 {
                break;
            }
            self.pending.pop_front();
            self.side = side;
            self.machine.hit(Some(side));
        }
        // the stimulus as the behaviour sees it now (the last change that is due)
        while self.stimulus.len() > 1 && self.stimulus[1].0 <= t + 1e-9 {
            self.stimulus.pop_front();
        }
        let held = self
            .stimulus
            .front()
            .is_some_and(|&(at, s)| s && at <= t + 1e-9);
        if held && matches!(self.machine.phase(), PMothPhase::Surge { .. }) {
            // turning waits for the stimulus to end: the surge's clock restarts
            self.machine.hit(Some(self.side));
        }
        let turning = matches!(
            self.machine.phase(),
            PMothPhase::Zigzag { .. } | PMothPhase::Loop
        );
        let (mut v, w) = self.machine.advance(dt);
        if turning {
            v += moth.turning_speed_mps;
        }
        BodyVelocity::new(v, 0.0, w)
    }
}
