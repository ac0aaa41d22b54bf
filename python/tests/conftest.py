"""Shared helpers: the repository, the `cpt-arena` binary the module is checked against."""
import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def binary() -> Path:
    """The `cpt-arena` binary: $CPT_ARENA_BIN, else the repository's release or debug build."""
    given = os.environ.get("CPT_ARENA_BIN")
    if given:
        return Path(given)
    for profile in ("release", "debug"):
        path = REPO / "target" / profile / "cpt-arena"
        if path.exists():
            return path
    found = shutil.which("cpt-arena")
    if found:
        return Path(found)
    pytest.skip("no cpt-arena binary: build it with `cargo build --release` or set CPT_ARENA_BIN")


def run_binary(*args: str) -> subprocess.CompletedProcess:
    """Runs the binary in the repository (so its relative default paths resolve) and checks it."""
    done = subprocess.run([str(binary()), *args], cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 0, f"cpt-arena {' '.join(args)} exited {done.returncode}: {done.stderr}"
    return done


@pytest.fixture
def repo() -> Path:
    return REPO
