"""A Gymnasium environment on cpt-arena's trial: the agent decides every control period.

``PlumeTrackingEnv`` steps one trial of the simulator one control period at a time (0.4 s on
the robot, 0.07 s for the moth-scale point agent). It is the same trial as the binary's: the
same seeds, start, plume, sensor, wheels and outcome rules, so ``reset(seed=S)`` begins
``cpt-arena run --seed S`` (trial 0 of master seed S), and answering every step with the
built-in controller's action (``expert="gp"``, ``info["expert_action"]``) gives that trial's
trajectory exactly.

Spaces (SI units):

- **action**: a velocity ``(vx, vy, wz)`` held over the next period, m/s, m/s, rad/s, in the
  body frame (``action_frame="body"``: x forward, y to the left) or the wind frame
  (``action_frame="wind"``: x downwind, y to the left of downwind, turned by the body's
  heading at the step). The box is the body's limits; larger values saturate as the motors
  (or the point agent's speed limit) do.
- **observation**: the last ``window`` sensor samples, V, oldest first (4 on both bodies:
  one control period of the robot, the GP model's sliding window for the point agent); before
  the first sample, what the sensor reads at the start (unsampled). With ``observe_pose`` or
  ``observe_wind`` it is a dict with ``volts``, ``pose`` (x m, y m, heading rad in
  [-pi, pi)) and ``wind`` (the flow at the body, m/s, arena frame).
- **reward** (default, :func:`shaped_reward`): 10 per metre of progress toward the source
  over the period, -0.01 per period, +10 on success. Pass ``reward_fn(previous_info, info)``
  to replace it.
- ``terminated`` on success (the body's centre within the success radius); ``truncated`` at
  the time limit, on leaving an open field, or on an error outcome (``info["outcome"]``).

Options: ``robot`` (a robot file) and ``scale`` (the displacement scale) as for
:func:`cpt_arena.run_trial`; ``expert`` (a built-in controller whose answer to every step is
``info["expert_action"]``, with ``model`` for the gp); ``record=True`` keeps the trajectory
(:meth:`PlumeTrackingEnv.trajectory`); ``odour="replay"`` (or ``"mean"``) with
``odour_record`` (an array record of ``cpt-arena tunnel``) makes the point agent sense it
instead of the live plume, as the paper's simulation does.
"""
from __future__ import annotations

import json
import math
from typing import Any, Callable, Dict, Optional

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - only without the optional dependency
    raise ImportError(
        "cpt_arena.gym needs gymnasium: pip install 'gymnasium==1.4.0' (or the module's [gym] extra)"
    ) from e

from . import _arena_path, _core, _file, _odour, _with_state_array, data_path

#: The registered environments: id -> (arena, body).
ENVIRONMENTS = {
    "cpt_arena/RobotOpen-v0": ("robot-open", "robot"),
    "cpt_arena/RobotObstacle-v0": ("robot-obstacle", "robot"),
    "cpt_arena/RobotOffaxis-v0": ("robot-offaxis", "robot"),
    "cpt_arena/RobotOpenTurned30-v0": ("robot-open-turned30", "robot"),
    "cpt_arena/TunnelOpen-v0": ("tunnel-open", "point"),
    "cpt_arena/TunnelObstacle-v0": ("tunnel-obstacle", "point"),
}


def shaped_reward(previous: Dict[str, Any], info: Dict[str, Any]) -> float:
    """The default reward: 10 per metre closer to the source over the period, -0.01 per
    period, and +10 when the period ends in success."""
    progress = previous["distance_to_source_m"] - info["distance_to_source_m"]
    bonus = 10.0 if info["outcome"] == "success" else 0.0
    return 10.0 * progress - 0.01 + bonus


class PlumeTrackingEnv(gymnasium.Env):
    """One trial of cpt-arena per episode, one control period per step (see the module)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        arena: str = "robot-open",
        body: str = "robot",
        *,
        robot: Optional[str] = None,
        scale: Optional[float] = None,
        action_frame: str = "body",
        observe_pose: bool = False,
        observe_wind: bool = False,
        reward_fn: Optional[Callable[[Dict[str, Any], Dict[str, Any]], float]] = None,
        expert: Optional[str] = None,
        model: Optional[str] = None,
        record: bool = False,
        odour: Optional[str] = None,
        odour_record: Optional[str] = None,
        render_mode: Optional[str] = None,
        render_width: int = 360,
    ):
        if body not in ("robot", "point"):
            raise _core.Error(f"unknown body `{body}` (choose robot or point)")
        if action_frame not in ("body", "wind"):
            raise _core.Error(f"unknown action frame `{action_frame}` (choose body or wind)")
        if render_mode not in (None, "rgb_array"):
            raise _core.Error(f"unknown render mode `{render_mode}` (choose rgb_array)")
        if model is not None and expert != "gp":
            raise _core.Error("a model file is used by the gp expert only")
        args = {
            "arena": _arena_path(arena),
            "robot": None if body == "point" else _file(robot, data_path("robots", "mecanum.urdf")),
            "point_agent": body == "point",
            # The expert is the set-up's controller; without one, a controller that uses no
            # model stands in (it is never asked).
            "controller": expert or "upwind",
            "model": _file(model, data_path("robots", "moth-gp.json")) if expert == "gp" else None,
            "scale": scale,
            "start": None,
            "odour": _odour(odour, odour_record),
        }
        self._core = _core.Stepper(args, expert is not None, bool(record))
        self.body = body
        self.action_frame = action_frame
        self.observe_pose = observe_pose
        self.observe_wind = observe_wind
        self.reward_fn = reward_fn or shaped_reward
        self.render_mode = render_mode
        self.render_width = int(render_width)
        bounds, source, radius, time_limit = self._core.geometry
        x0, x1, y0, y1 = bounds
        #: The field's bounds (x_min, x_max, y_min, y_max), m.
        self.bounds = bounds
        #: The source (x, y), m, and the success radius around it, m.
        self.source = source
        self.success_radius_m = radius
        #: A trial's time limit, s.
        self.time_limit_s = time_limit
        self.control_period_s = self._core.control_period_s
        vx, vy, wz = self._core.limits
        limits = np.array([vx, vy, wz], dtype=np.float64)
        self.action_space = spaces.Box(-limits, limits, dtype=np.float64)
        volts = spaces.Box(0.0, self._core.volts_max, shape=(self._core.window_len,), dtype=np.float64)
        if observe_pose or observe_wind:
            parts = {"volts": volts}
            if observe_pose:
                # The field with a metre's margin: a body that leaves an open field ends the
                # episode within a period, well inside it.
                parts["pose"] = spaces.Box(
                    np.array([x0 - 1.0, y0 - 1.0, -math.pi]),
                    np.array([x1 + 1.0, y1 + 1.0, math.pi]),
                    dtype=np.float64,
                )
            if observe_wind:
                parts["wind"] = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float64)
            self.observation_space = spaces.Dict(parts)
        else:
            self.observation_space = volts
        self._info: Optional[Dict[str, Any]] = None
        self.seed_used: Optional[int] = None

    def _observation(self):
        volts = self._core.window()
        if not (self.observe_pose or self.observe_wind):
            return volts
        obs = {"volts": volts}
        if self.observe_pose:
            x, y, h = self._core.pose()
            h = (h + math.pi) % (2.0 * math.pi) - math.pi
            obs["pose"] = np.array([x, y, h])
        if self.observe_wind:
            obs["wind"] = np.array(self._core.wind())
        return obs

    def _make_info(self) -> Dict[str, Any]:
        c = self._core
        info = {
            "t_s": c.t_s(),
            "pose": c.pose(),
            "distance_to_source_m": c.distance_to_source_m(),
            "outcome": c.outcome(),
            "period_volts": c.period(),
        }
        if c.expert is not None:
            info["expert_action"] = c.expert_action()
        return info

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        """Starts trial 0 of master seed ``seed`` (without one, a seed drawn from the
        environment's own generator, itself seeded by the first ``reset(seed=...)``)."""
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**63 - 1))
        self.seed_used = int(seed)
        self._core.reset(self.seed_used)
        self._info = self._make_info()
        return self._observation(), dict(self._info)

    def step(self, action):
        if self._info is None:
            raise _core.Error("reset the environment before stepping it")
        a = np.asarray(action, dtype=np.float64).reshape(3)
        self._core.step(float(a[0]), float(a[1]), float(a[2]), self.action_frame)
        info = self._make_info()
        reward = float(self.reward_fn(self._info, info))
        outcome = info["outcome"]
        terminated = outcome == "success"
        truncated = outcome is not None and not terminated
        if outcome is not None:
            info["record"] = json.loads(self._core.record())
        self._info = info
        return self._observation(), reward, terminated, truncated, dict(info)

    def expert_action(self) -> Optional[np.ndarray]:
        """The built-in expert's action for this step, body frame (``expert=`` only)."""
        a = self._core.expert_action()
        return None if a is None else np.array(a, dtype=np.float64)

    def trajectory(self) -> Dict[str, Any]:
        """The episode's trajectory so far (``record=True``): NumPy arrays ``t_s``, ``x_m``,
        ``y_m``, ``heading_rad``, ``volts`` and ``state``, one per sensor sample."""
        return _with_state_array(self._core.trajectory())

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._core.render(self.render_width)


def register_envs() -> None:
    """Registers every id of :data:`ENVIRONMENTS` with Gymnasium (done on import)."""
    for env_id, (arena, body) in ENVIRONMENTS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="cpt_arena.gym:PlumeTrackingEnv",
            kwargs={"arena": arena, "body": body},
        )


register_envs()
