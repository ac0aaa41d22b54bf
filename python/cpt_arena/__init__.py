"""cpt-arena from Python: trials, batches and a Gymnasium environment on the simulator's core.

The trials are the Rust crate's own, so a trial run from here is the same pure function of
(inputs, seed) as the ``cpt-arena`` binary's and writes the same ``trials.jsonl`` rows::

    import cpt_arena
    trial = cpt_arena.run_trial("robot-open", controller="gp", seed=1)
    print(trial.outcome, trial.record["time_to_source_s"])
    trial.trajectory["x_m"]          # NumPy arrays: t_s, x_m, y_m, heading_rad, volts; state

    batch = cpt_arena.run_batch("robot-open", controller="pmoth", trials=200, seed=1, out="b")
    print(batch.summary["rate"])

A controller of your own is a subclass of :class:`Controller`; the Gymnasium environment is
``cpt_arena.gym.PlumeTrackingEnv`` (``gymnasium.make("cpt_arena/RobotOpen-v0")``).

Units are SI throughout: metres, seconds, radians, volts.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Dict, List, Optional, Union

import numpy as np

from . import _core
from ._core import (
    ArenaFile,
    ControllerSetup,
    Error,
    ModelFile,
    RobotFile,
    load_arena,
    load_model,
    load_robot,
)

__all__ = [
    "ArenaFile",
    "Batch",
    "Controller",
    "ControllerSetup",
    "Error",
    "ModelFile",
    "RobotFile",
    "Trial",
    "data_path",
    "load_arena",
    "load_model",
    "load_robot",
    "run_batch",
    "run_trial",
    "shipped_arenas",
]

__version__ = _core.VERSION

_DATA = Path(__file__).resolve().parent / "data"

#: The built-in controllers, by the names the binary's ``--controller`` takes.
CONTROLLERS = ("gp", "pmoth", "casting", "random", "upwind")


def data_path(*parts: str) -> Path:
    """A file shipped with the module: ``data_path("arenas", "robot-open.toml")``,
    ``data_path("robots", "mecanum.urdf")``, ``data_path("robots", "moth-gp.json")``."""
    path = _DATA.joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"{path}: not a file shipped with cpt_arena")
    return path


def shipped_arenas() -> List[str]:
    """The names of the shipped arenas (``robot-open``, ``tunnel-open``, ...)."""
    return sorted(p.stem for p in (_DATA / "arenas").glob("*.toml"))


PathLike = Union[str, "os.PathLike[str]"]


def _arena_path(arena: Union[PathLike, ArenaFile]) -> str:
    """A loaded arena's file, a shipped arena's name (``robot-open``) or a path."""
    if isinstance(arena, ArenaFile):
        return arena.path
    text = os.fspath(arena)
    if os.sep not in text and "/" not in text and not text.endswith(".toml"):
        if (_DATA / "arenas" / f"{text}.toml").exists():
            return str(_DATA / "arenas" / f"{text}.toml")
        raise Error(
            f"no shipped arena `{text}` (choose one of {', '.join(shipped_arenas())}, or give a path)"
        )
    return text


def _file(value: Union[None, PathLike, RobotFile, ModelFile], default: Optional[Path]) -> Optional[str]:
    if value is None:
        return None if default is None else str(default)
    if isinstance(value, (RobotFile, ModelFile)):
        return value.path
    return os.fspath(value)


class Controller:
    """A controller written in Python.

    Override :meth:`tick`, called every control period (0.4 s on the robot, 0.07 s for the
    point agent) with the time and the sensor samples (V, NumPy array, oldest first) taken
    since the last tick (none at time 0). It returns the body-frame velocity to hold until the
    next tick, ``(vx_mps, vy_mps, wz_radps)``, or with a state label as a fourth element
    (letters, digits, ``_`` and ``-``; it goes to the trajectory's ``state`` column).

    :meth:`reset` is called before every trial with a :class:`ControllerSetup` (control and
    sensor periods, the upwind direction in the body frame at the start, the displacement
    scale, and ``wind_to_body`` to turn wind-frame vectors into the body frame exactly as the
    simulator does for an external program).

    An exception raised by either ends the trial with the outcome ``controller_error`` and the
    exception's type, message and traceback in its record. One object serves the trials of a
    batch one after another, so the batch runs on one thread.
    """

    #: The name in every output (default: the class's name).
    name: Optional[str] = None

    def reset(self, setup: ControllerSetup) -> None:  # noqa: D401 - a hook
        """Called once before every trial."""

    def tick(self, t_s: float, volts: Any):
        """The body-frame velocity for the next control period."""
        raise NotImplementedError("a Controller subclass implements tick(t_s, volts)")


def _odour(odour, record):
    if odour in (None, "live"):
        if record is not None:
            raise Error("an odour record is sensed with odour='replay' or odour='mean'")
        return None
    if record is None:
        raise Error(f"odour='{odour}' needs odour_record, an array record (DIR/ENV/array.csv of `cpt-arena tunnel`)")
    return (str(odour), os.fspath(record))


def _setup_args(arena, robot, point_agent, controller, model, scale, start, odour=None, odour_record=None) -> Dict[str, Any]:
    name = controller if isinstance(controller, str) else None
    if name is not None and name not in CONTROLLERS:
        raise Error(f"unknown controller `{name}` (choose one of {', '.join(CONTROLLERS)}, or pass a Controller)")
    if model is not None and name != "gp":
        raise Error("a model file is used by the gp controller only")
    default_model = data_path("robots", "moth-gp.json") if name == "gp" else None
    return {
        "arena": _arena_path(arena),
        "robot": None if point_agent else _file(robot, data_path("robots", "mecanum.urdf")),
        "point_agent": bool(point_agent),
        "controller": name,
        "model": _file(model, default_model),
        "scale": None if scale is None else float(scale),
        "start": start,
        "odour": _odour(odour, odour_record),
    }


def _controller_object(controller) -> Optional[object]:
    if isinstance(controller, str):
        return None
    if not callable(getattr(controller, "tick", None)):
        raise Error("a controller is a built-in name or an object with tick(t_s, volts)")
    return controller


def _with_state_array(trajectory: Optional[Dict[str, Any]]) -> Optional[Dict[str, Any]]:
    """The trajectory with its state labels as a NumPy array of str, like its other columns."""
    if trajectory is not None:
        trajectory["state"] = np.asarray(trajectory["state"], dtype=str)
    return trajectory


class Trial:
    """One finished trial: its ``record`` (the ``trials.jsonl`` row, as a dict), its
    ``outcome`` and its ``trajectory`` (NumPy arrays ``t_s``, ``x_m``, ``y_m``,
    ``heading_rad``, ``volts`` and ``state``, one entry per sensor sample)."""

    def __init__(self, record: Dict[str, Any], outcome: str, trajectory: Optional[Dict[str, Any]]):
        self.record = record
        self.outcome = outcome
        self.trajectory = _with_state_array(trajectory)

    @property
    def success(self) -> bool:
        """True when the body reached the source's success circle in time."""
        return self.outcome == "success"

    def __repr__(self) -> str:
        r = self.record
        when = f" at {r['time_to_source_s']:.1f} s" if r.get("time_to_source_s") is not None else ""
        return (
            f"Trial(index {r['index']}, {self.outcome}{when}, path {r['path_length_m']:.2f} m, "
            f"{r['final_distance_m']:.3f} m from the source at {r['end_time_s']:.1f} s)"
        )


def run_trial(
    arena: Union[PathLike, ArenaFile] = "robot-open",
    *,
    controller: Union[str, Controller] = "gp",
    robot: Union[None, PathLike, RobotFile] = None,
    model: Union[None, PathLike, ModelFile] = None,
    seed: int = 0,
    index: int = 0,
    scale: Optional[float] = None,
    point_agent: bool = False,
    start: Optional[int] = None,
    odour: Optional[str] = None,
    odour_record: Optional[PathLike] = None,
    trajectory: bool = True,
) -> Trial:
    """Runs trial ``index`` of master seed ``seed`` (``cpt-arena run --seed SEED`` is trial 0)
    and returns it.

    ``arena`` is a shipped arena's name, a path or a loaded :class:`ArenaFile`; ``robot``
    defaults to the shipped robot and ``model`` (gp only) to the shipped model; ``scale``
    overrides the robot file's displacement scale; ``point_agent`` runs the moth-scale point
    agent instead of the robot; ``start`` fixes the start pose (default: trial i from start i
    modulo the arena's starts); ``odour="replay"`` (or ``"mean"``) with ``odour_record`` (an
    array record, ``DIR/ENV/array.csv`` of ``cpt-arena tunnel``) makes the point agent sense
    the record instead of the live plume, as the tunnel experiment does. The GIL is released
    while the trial runs; Ctrl-C interrupts.
    """
    args = _setup_args(arena, robot, point_agent, controller, model, scale, start, odour, odour_record)
    record, outcome, traj = _core.run_trial(args, _controller_object(controller), int(seed), int(index), bool(trajectory))
    return Trial(json.loads(record), outcome, traj)


class Batch:
    """A finished batch: ``rows`` (the ``trials.jsonl`` rows, as dicts, in index order),
    ``summary`` (``summary.json``) and ``out``, the directory holding both."""

    def __init__(self, rows: List[Dict[str, Any]], summary: Dict[str, Any], out: Optional[Path]):
        self.rows = rows
        self.summary = summary
        self.out = out

    @property
    def successes(self) -> int:
        return int(self.summary["successes"])

    @property
    def rate(self) -> float:
        return float(self.summary["rate"])

    def __len__(self) -> int:
        return len(self.rows)

    def __repr__(self) -> str:
        s = self.summary
        lo, hi = s["rate_ci95"]
        return (
            f"Batch({s['successes']}/{s['n']} successes, rate {100 * s['rate']:.1f} % "
            f"(95 % CI {100 * lo:.1f}-{100 * hi:.1f} %){'' if self.out is None else f', in {self.out}'})"
        )


def run_batch(
    arena: Union[PathLike, ArenaFile] = "robot-open",
    *,
    controller: Union[str, Controller] = "gp",
    robot: Union[None, PathLike, RobotFile] = None,
    model: Union[None, PathLike, ModelFile] = None,
    trials: int = 200,
    seed: int = 0,
    jobs: Optional[int] = None,
    out: Optional[PathLike] = None,
    resume: bool = False,
    scale: Optional[float] = None,
    point_agent: bool = False,
    start: Optional[int] = None,
    odour: Optional[str] = None,
    odour_record: Optional[PathLike] = None,
) -> Batch:
    """Runs ``trials`` trials of master seed ``seed`` on ``jobs`` threads (default: every core),
    exactly as ``cpt-arena batch`` does: the same rows, for any number of threads.

    With ``out`` the batch directory is kept there (``experiment.json``, ``trials.jsonl``,
    ``timing.jsonl``, ``summary.json``) and ``resume=True`` continues one; without it the batch
    runs in a temporary directory. The GIL is released while trials run; Ctrl-C stops the batch
    after flushing its finished trials and raises KeyboardInterrupt. A Python controller's
    trials run on one thread. ``odour`` and ``odour_record`` are as for :func:`run_trial`.
    """
    args = _setup_args(arena, robot, point_agent, controller, model, scale, start, odour, odour_record)
    obj = _controller_object(controller)
    if out is None:
        with tempfile.TemporaryDirectory(prefix="cpt-arena-batch-") as tmp:
            rows, summary = _core.run_batch_into(args, obj, int(seed), int(trials), jobs, tmp, False)
            where = None
    else:
        rows, summary = _core.run_batch_into(args, obj, int(seed), int(trials), jobs, os.fspath(out), bool(resume))
        where = Path(out)
    return Batch([json.loads(r) for r in rows], json.loads(summary), where)
