"""The module's loaders, trials and batches against the binary's own files."""
import json
import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import cpt_arena
from conftest import REPO, run_binary


def test_loaded_files_print_what_they_hold():
    arena = cpt_arena.load_arena(cpt_arena.data_path("arenas", "robot-open.toml"))
    text = repr(arena)
    assert "1.800 x 1.350 m" in text and "source at" in text and "wind 0.85 m/s" in text
    assert arena.steps["control_s"] == pytest.approx(0.4)
    robot = cpt_arena.load_robot(cpt_arena.data_path("robots", "mecanum.urdf"))
    assert "4 wheels" in repr(robot) and robot.max_forward_speed_mps > robot.max_omnidirectional_speed_mps
    model = cpt_arena.load_model(cpt_arena.data_path("robots", "moth-gp.json"))
    assert model.input_dim == 4 and "training rows" in repr(model)
    (mean, std) = model.predict([0.2, 0.2, 0.2, 0.2])
    assert all(math.isfinite(v) for v in mean) and min(std) > 0


def test_a_bad_file_is_an_error_naming_it(tmp_path):
    bad = tmp_path / "arena.toml"
    bad.write_text("name = 3\n")
    with pytest.raises(cpt_arena.Error, match="arena.toml"):
        cpt_arena.load_arena(bad)
    with pytest.raises(cpt_arena.Error, match="no shipped arena"):
        cpt_arena.run_trial("no-such-arena")
    with pytest.raises(cpt_arena.Error, match="unknown controller"):
        cpt_arena.run_trial(controller="moth")


def test_a_trial_is_the_binarys_row_and_trajectory(tmp_path):
    trial = cpt_arena.run_trial("robot-open", controller="pmoth", seed=4)
    run_binary("run", "--arena", "arenas/robot-open.toml", "--controller", "pmoth", "--seed", "4", "--out", str(tmp_path / "run"))
    csv = (tmp_path / "run" / "trajectory.csv").read_text().splitlines()
    t = trial.trajectory
    ours = ["t_s,x_m,y_m,heading_rad,volts,state"] + [
        f"{t['t_s'][i]:.3f},{t['x_m'][i]:.6f},{t['y_m'][i]:.6f},{t['heading_rad'][i]:.6f},{t['volts'][i]:.6f},{t['state'][i]}"
        for i in range(len(t["t_s"]))
    ]
    assert ours == csv
    assert isinstance(t["x_m"], np.ndarray) and t["x_m"].dtype == np.float64
    run_binary("batch", "--arena", "arenas/robot-open.toml", "--controller", "pmoth", "--seed", "4", "--trials", "1", "--out", str(tmp_path / "b"))
    row = json.loads((tmp_path / "b" / "trials.jsonl").read_text().splitlines()[0])
    assert trial.record == row


def test_a_batch_writes_the_binarys_rows_for_any_number_of_threads(tmp_path):
    run_binary("batch", "--arena", "arenas/robot-open.toml", "--controller", "casting", "--seed", "9", "--trials", "12", "--out", str(tmp_path / "bin"))
    expected = (tmp_path / "bin" / "trials.jsonl").read_bytes()
    for jobs in (1, 2):
        out = tmp_path / f"py{jobs}"
        batch = cpt_arena.run_batch("robot-open", controller="casting", seed=9, trials=12, jobs=jobs, out=out)
        assert (out / "trials.jsonl").read_bytes() == expected
        assert len(batch) == 12 and batch.summary["n"] == 12
    assert "successes" in repr(batch)


class Upwind(cpt_arena.Controller):
    """examples/external/upwind.py in Python: 0.1 m/s upwind, whatever the odour."""

    name = "upwind-py"

    def reset(self, setup):
        self.velocity = setup.wind_to_body(-0.1, 0.0)

    def tick(self, t_s, volts):
        return (self.velocity[0], self.velocity[1], 0.0, "upwind")


def test_a_python_controller_gives_the_external_programs_rows(tmp_path):
    program = f"python3 {REPO / 'examples' / 'external' / 'upwind.py'}"
    run_binary(
        "batch", "--arena", "arenas/robot-open.toml", "--controller", "external", "--exec", program, "--seed", "2", "--trials", "4",
        "--out", str(tmp_path / "ext"),
    )
    expected = [json.loads(l) for l in (tmp_path / "ext" / "trials.jsonl").read_text().splitlines()]
    batch = cpt_arena.run_batch("robot-open", controller=Upwind(), seed=2, trials=4)
    assert batch.rows == expected
    run_binary(
        "run", "--arena", "arenas/robot-open.toml", "--controller", "external", "--exec", program, "--seed", "2", "--out", str(tmp_path / "one"),
    )
    trial = cpt_arena.run_trial("robot-open", controller=Upwind(), seed=2)
    states = [l.rsplit(",", 1)[1] for l in (tmp_path / "one" / "trajectory.csv").read_text().splitlines()[1:]]
    assert list(trial.trajectory["state"]) == states


class Failing(cpt_arena.Controller):
    def tick(self, t_s, volts):
        if t_s > 1.0:
            return 1.0 / 0.0
        return (0.0, 0.0, 0.0)


class Malformed(cpt_arena.Controller):
    def tick(self, t_s, volts):
        return "forward"


def test_a_controller_that_raises_ends_its_trial_as_controller_error():
    trial = cpt_arena.run_trial(controller=Failing(), seed=1)
    assert trial.outcome == "controller_error"
    failure = trial.record["controller_error"]
    assert failure["reason"].startswith("ZeroDivisionError") and failure["t_s"] == pytest.approx(1.2)
    assert "Traceback" in failure["stderr"] and "tick" in failure["stderr"]
    bad = cpt_arena.run_trial(controller=Malformed(), seed=1)
    assert bad.outcome == "controller_error" and "not (vx_mps" in bad.record["controller_error"]["reason"]


class Interrupting(cpt_arena.Controller):
    """Raises KeyboardInterrupt (as Ctrl-C would) in the fourth trial."""

    def __init__(self):
        self.trials = 0

    def reset(self, setup):
        self.trials += 1

    def tick(self, t_s, volts):
        if self.trials == 4 and t_s > 2.0:
            raise KeyboardInterrupt
        return (0.05, 0.0, 0.0)


def test_an_interrupted_batch_keeps_its_finished_trials_and_resumes(tmp_path):
    out = tmp_path / "b"
    with pytest.raises(KeyboardInterrupt):
        cpt_arena.run_batch("robot-open", controller=Interrupting(), seed=3, trials=6, out=out)
    rows = (out / "trials.jsonl").read_text().splitlines()
    assert len(rows) == 3, "the three finished trials are on disk, the interrupted one is not"
    batch = cpt_arena.run_batch(
        "robot-open", controller=Interrupting(), seed=3, trials=6, out=out, resume=True
    )
    assert len(batch) == 6 and [r["index"] for r in batch.rows] == list(range(6))


def test_ctrl_c_stops_a_batch_after_flushing_its_finished_trials(tmp_path):
    out = tmp_path / "b"
    # Python raises KeyboardInterrupt on SIGINT only when the signal was not ignored at its
    # start (a child of a background job inherits SIG_IGN): install the default handler.
    script = (
        "import signal\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "import cpt_arena\n"
        f"cpt_arena.run_batch('robot-open', controller='pmoth', trials=20000, seed=1, jobs=1, out={str(out)!r})\n"
    )
    child = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    rows = out / "trials.jsonl"
    deadline = time.time() + 60
    while time.time() < deadline and (not rows.exists() or rows.stat().st_size == 0):
        time.sleep(0.05)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert child.returncode != 0 and "KeyboardInterrupt" in err, err
    lines = rows.read_text().splitlines()
    assert 1 <= len(lines) < 20000
    assert [json.loads(line)["index"] for line in lines] == list(range(len(lines)))


def pulsing_array_record(path, seconds=10.0):
    """An array record of the tunnel's 45 sensors (`frame,t_s,s00..s44`, V at 15 Hz): clean air
    everywhere, with a pulse every 2 s on the middle row of sensors."""
    lines = ["frame,t_s," + ",".join(f"s{k:02}" for k in range(45))]
    for f in range(int(seconds * 15)):
        t = f / 15.0
        pulse = max(0.0, math.sin(math.pi * t))
        volts = [0.12 + (0.6 * pulse if k % 5 == 2 else 0.0) for k in range(45)]
        lines.append(f"{f},{t:.4f}," + ",".join(f"{v:.4f}" for v in volts))
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_recorded_odour_is_sensed_instead_of_the_plume_and_hashed_in_the_row(tmp_path):
    import hashlib

    record = pulsing_array_record(tmp_path / "array.csv")
    runs = [
        cpt_arena.run_trial(
            "tunnel-open", controller="pmoth", point_agent=True, seed=2,
            odour="replay", odour_record=record,
        )
        for _ in range(2)
    ]
    assert runs[0].record == runs[1].record
    digest = hashlib.sha256(record.read_bytes()).hexdigest()
    assert runs[0].record["inputs"]["odour_record"] == digest
    volts = runs[0].trajectory["volts"]
    assert volts.min() >= 0.12 - 1e-6 and volts.max() <= 0.72 + 1e-6
    live = cpt_arena.run_trial("tunnel-open", controller="pmoth", point_agent=True, seed=2)
    assert "odour_record" not in live.record["inputs"] or live.record["inputs"]["odour_record"] is None
    with pytest.raises(cpt_arena.Error, match="odour_record"):
        cpt_arena.run_trial("tunnel-open", point_agent=True, odour="replay")
    with pytest.raises(cpt_arena.Error, match="point agent"):
        cpt_arena.run_trial("robot-open", controller="pmoth", odour="mean", odour_record=record)
