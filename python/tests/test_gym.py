"""The Gymnasium environment: Gymnasium's own checker, reproducible resets, the binary's
trajectory under the built-in GP's actions, and no memory growing with steps."""
import json
import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cpt_arena.gym
from cpt_arena.gym import ENVIRONMENTS, PlumeTrackingEnv
from conftest import run_binary


@pytest.mark.parametrize("env_id", sorted(ENVIRONMENTS))
def test_check_env_passes_for_every_registered_id(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    frame = env.unwrapped.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.close()


def test_an_id_that_names_the_module_imports_it():
    env = gymnasium.make("cpt_arena.gym:cpt_arena/TunnelOpen-v0")
    assert isinstance(env.unwrapped, PlumeTrackingEnv) and env.unwrapped.body == "point"


def test_the_options_give_dict_observations_and_a_wind_frame_action():
    env = PlumeTrackingEnv("robot-open", observe_pose=True, observe_wind=True, action_frame="wind")
    check_env(env)
    obs, info = env.reset(seed=3)
    assert set(obs) == {"volts", "pose", "wind"}
    # Upwind in the wind frame is -x: the body closes on the source, which is upwind.
    d0 = info["distance_to_source_m"]
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step(np.array([-0.1, 0.0, 0.0]))
    assert info["distance_to_source_m"] < d0 - 0.2
    assert np.all(np.isfinite(obs["wind"])) and np.hypot(*obs["wind"]) > 0.3


def test_a_reset_with_a_seed_is_reproducible():
    env = PlumeTrackingEnv("tunnel-open", "point")
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=11)
        rng = np.random.default_rng(0)
        seen = [obs]
        for _ in range(50):
            obs, *_ = env.step(rng.uniform(env.action_space.low, env.action_space.high))
            seen.append(obs)
        runs.append(np.concatenate(seen))
    assert np.array_equal(runs[0], runs[1])
    env.reset(seed=12)
    other = np.concatenate([env.step(np.zeros(3))[0] for _ in range(50)])
    assert not np.array_equal(other, runs[0][4:])


def test_the_gp_experts_actions_give_the_binarys_trajectory(tmp_path):
    seed = 5
    env = PlumeTrackingEnv("robot-open", expert="gp", record=True)
    obs, info = env.reset(seed=seed)
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(np.array(info["expert_action"]))
        steps += 1
        if terminated or truncated:
            break
    run_binary("run", "--arena", "arenas/robot-open.toml", "--controller", "gp", "--seed", str(seed), "--out", str(tmp_path / "run"))
    csv = (tmp_path / "run" / "trajectory.csv").read_text().splitlines()
    t = env.trajectory()
    ours = ["t_s,x_m,y_m,heading_rad,volts,state"] + [
        f"{t['t_s'][i]:.3f},{t['x_m'][i]:.6f},{t['y_m'][i]:.6f},{t['heading_rad'][i]:.6f},{t['volts'][i]:.6f},{t['state'][i]}"
        for i in range(len(t["t_s"]))
    ]
    assert ours == csv
    assert "gp" in set(t["state"]) and len(t["t_s"]) > 20
    trial = json.loads((tmp_path / "run" / "trial.json").read_text())
    assert info["outcome"] == trial["outcome"]
    assert info["record"]["path_length_m"] == trial["path_length_m"]
    # One step per control period (the last one ends within its period, or at the time limit).
    assert abs(steps - info["t_s"] / 0.4) <= 1.0


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


@pytest.mark.parametrize("env_id", ["cpt_arena/TunnelOpen-v0", "cpt_arena/RobotOpen-v0"])
def test_a_thousand_steps_allocate_no_growing_memory(env_id):
    import tracemalloc

    env = gymnasium.make(env_id).unwrapped
    rng = np.random.default_rng(1)

    def run(n):
        env.reset(seed=1)
        for _ in range(n):
            _, _, terminated, truncated, _ = env.step(rng.uniform(env.action_space.low, env.action_space.high))
            if terminated or truncated:
                env.reset()

    run(1000)
    tracemalloc.start()
    before_rss, (before, _) = rss_bytes(), tracemalloc.get_traced_memory()
    run(1000)
    after_rss, (after, _) = rss_bytes(), tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert after - before < 64 * 1024, f"Python objects grew by {after - before} bytes"
    assert after_rss - before_rss < 4 * 1024 * 1024, f"the process grew by {after_rss - before_rss} bytes"


def test_the_point_agent_senses_a_recorded_odour_when_given_one(tmp_path):
    from test_module import pulsing_array_record

    record = pulsing_array_record(tmp_path / "array.csv")
    env = PlumeTrackingEnv("tunnel-open", "point", odour="replay", odour_record=str(record))
    check_env(env)
    seen = []
    for _ in range(2):
        obs, _ = env.reset(seed=4)
        frames = [obs] + [env.step(np.array([0.01, 0.0, 0.0]))[0] for _ in range(40)]
        seen.append(np.concatenate(frames))
    assert np.array_equal(seen[0], seen[1])
    assert seen[0].min() >= 0.12 - 1e-6 and seen[0].max() <= 0.72 + 1e-6
