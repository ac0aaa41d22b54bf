//! Every seed and every random stream of the crate, derived in one place.
//!
//! A seed is derived from (master, index, purpose) alone ([`derive_seed`]), never from a shared
//! sequence, so any split of trials across threads, shards or machines gives the same seeds.
//!
//! **A trial** (robot or point agent) has two seeds, derived from the experiment's master seed
//! and the trial's index ([`trial_seeds`]): environment and controller, so that two controllers
//! can face the same plume. Each purpose draws from its own ChaCha8 stream of the seed it
//! belongs to:
//!
//! | stream | seed | purpose |
//! |---|---|---|
//! | 0 | environment | the plume (meander, filament dispersion) |
//! | 1 | environment | the robot's (or agent's) sensor noise |
//! | 2 | controller | the controller's own randomness |
//! | 3 | environment | each wheel's true-speed factor |
//! | 4 | environment | the moment of a recorded odour at which a trial begins |
//!
//! **The training pipeline and the tunnel** derive a separate seed per purpose instead, and
//! draw from stream 0 of each ([`purpose_stream`]):
//!
//! | purpose | index | what it seeds |
//! |---|---|---|
//! | [`PURPOSE_MOTH`] | moth | one synthetic moth's parameters |
//! | [`PURPOSE_PLUME`] | trial | a moth trial's plume ([`MothTrialSeeds::plume`]) |
//! | [`PURPOSE_ARRAY`] | trial | the sensor array's ADC noise ([`MothTrialSeeds::array`]) |
//! | [`PURPOSE_START`] | trial | the moth's start heading and walk ([`MothTrialSeeds::moth`]) |
//! | [`PURPOSE_SELECT`] | 0 | the successful trials chosen for training |
//! | [`PURPOSE_CAP`] | 0 | the rows kept by the row cap |
//! | [`PURPOSE_RECORD`] | environment | the tunnel's array record of an environment |
//! | [`PURPOSE_TRAINING_DRAW`] | draw | a training draw's `dataset synth` seed |
//! | [`PURPOSE_BOOTSTRAP`] | resample | a bootstrap resample of recordings (`train --bootstrap`) |
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A seed derived from (master, index, purpose) alone, never from a shared sequence, so any
/// split of trials across threads, shards or machines gives the same seeds.
pub fn derive_seed(master: u64, index: u64, purpose: u64) -> u64 {
    mix64(mix64(mix64(master ^ 0x9e37_79b9_7f4a_7c15).wrapping_add(index)).wrapping_add(purpose))
}

/// Stream of the plume (environment seed).
pub const PLUME: u64 = 0;
/// Stream of the sensor's ADC noise (environment seed).
pub const SENSOR_NOISE: u64 = 1;
/// Stream of the controller (controller seed).
pub const CONTROLLER: u64 = 2;
/// Stream of the wheels' true-speed factors (environment seed).
pub const WHEELS: u64 = 3;
/// Stream of the moment a replayed odour record begins at (environment seed).
pub const ODOUR_PHASE: u64 = 4;
/// Stream of the start pose drawn from an arena's `[start_region]` (environment seed).
pub const START_POSE: u64 = 5;

/// Purpose of a synthetic moth's parameters (index: the moth).
pub const PURPOSE_MOTH: u64 = 0x6d6f_7468; // "moth"
/// Purpose of a moth trial's plume (index: the trial).
pub const PURPOSE_PLUME: u64 = 0x706c_756d; // "plum"
/// Purpose of a moth trial's sensor-array noise (index: the trial).
pub const PURPOSE_ARRAY: u64 = 0x6172_7279; // "arry"
/// Purpose of a moth trial's start heading and walking noise (index: the trial).
pub const PURPOSE_START: u64 = 0x7374_7274; // "strt"
/// Purpose of the choice of successful trials (index 0).
pub const PURPOSE_SELECT: u64 = 0x7365_6c65; // "sele"
/// Purpose of the row cap's subsample (index 0).
pub const PURPOSE_CAP: u64 = 0x6361_7072; // "capr"
/// Purpose of the tunnel's array record (index: the environment).
pub const PURPOSE_RECORD: u64 = 7;
/// Purpose of a training draw's master seed (index: the draw; `tunnel --training-draws`).
pub const PURPOSE_TRAINING_DRAW: u64 = 0x6472_6177; // "draw"
/// Purpose of a bootstrap resample of recordings (index: the resample).
pub const PURPOSE_BOOTSTRAP: u64 = 0x626f_6f74; // "boot"

/// The two seeds of a trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrialSeeds {
    /// Plume, meander and sensor noise.
    pub environment: u64,
    /// The controller's own random stream.
    pub controller: u64,
}

/// Seeds of trial `index` under `master`: environment and controller streams derived from
/// (master, index) alone.
pub fn trial_seeds(master: u64, index: u64) -> TrialSeeds {
    TrialSeeds {
        environment: derive_seed(master, index, 0),
        controller: derive_seed(master, index, 1),
    }
}

/// The seeds of one synthetic moth's trial in the wind tunnel, one per purpose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct MothTrialSeeds {
    /// The plume's randomness (meander, filament noise).
    pub plume: u64,
    /// The sensor array's ADC noise.
    pub array: u64,
    /// The moth's start heading and its walking noise.
    pub moth: u64,
}

/// Seeds of moth trial `index` of a training run with master seed `master`.
pub fn moth_trial_seeds(master: u64, index: u64) -> MothTrialSeeds {
    MothTrialSeeds {
        plume: derive_seed(master, index, PURPOSE_PLUME),
        array: derive_seed(master, index, PURPOSE_ARRAY),
        moth: derive_seed(master, index, PURPOSE_START),
    }
}

/// Stream `stream` of `seed`.
pub fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// The environment's streams for a seed: (plume, sensor noise).
pub fn environment_streams(seed: u64) -> (ChaCha8Rng, ChaCha8Rng) {
    (stream(seed, PLUME), stream(seed, SENSOR_NOISE))
}

/// The controller's stream for a controller seed.
pub fn controller_stream(seed: u64) -> ChaCha8Rng {
    stream(seed, CONTROLLER)
}

/// The one stream of a seed that was derived for a single purpose (the training pipeline's
/// per-purpose seeds): stream 0.
pub fn purpose_stream(seed: u64) -> ChaCha8Rng {
    stream(seed, 0)
}

/// The stream of purpose `purpose` for item `index` under `master`: [`purpose_stream`] of
/// [`derive_seed`].
pub fn purpose_stream_of(master: u64, index: u64, purpose: u64) -> ChaCha8Rng {
    purpose_stream(derive_seed(master, index, purpose))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_depend_on_master_index_and_purpose_only() {
        let a = derive_seed(1, 0, 0);
        assert_ne!(a, derive_seed(1, 1, 0));
        assert_ne!(a, derive_seed(1, 0, 1));
        assert_ne!(a, derive_seed(2, 0, 0));
        assert_eq!(a, derive_seed(1, 0, 0));
    }

    #[test]
    fn the_purposes_are_distinct() {
        let all = [
            PURPOSE_MOTH,
            PURPOSE_PLUME,
            PURPOSE_ARRAY,
            PURPOSE_START,
            PURPOSE_SELECT,
            PURPOSE_CAP,
            PURPOSE_RECORD,
            PURPOSE_TRAINING_DRAW,
        ];
        for (i, a) in all.iter().enumerate() {
            assert!(all[i + 1..].iter().all(|b| a != b));
        }
    }
}
