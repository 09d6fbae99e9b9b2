import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.world.rules import VecWorld
from harness.world.scenario import Scenario, load_scenario

# The installed console script, as a user runs it (beside this interpreter in a venv, or on PATH).
_BESIDE = Path(sys.executable).with_name("harness")
HARNESS = str(_BESIDE) if _BESIDE.is_file() else shutil.which("harness")


def fixed_scenario(uavs, target, obstacles=(), level=0, **extra) -> Scenario:
    """A scenario with explicit geometry: uavs = [(x, y, heading_deg, speed)] * 3, target = (x, y)."""
    state = {f"uav_{i}": {"x": u[0], "y": u[1], "heading_deg": u[2], "speed": u[3]} for i, u in enumerate(uavs)}
    state["target"] = {"x": target[0], "y": target[1], "heading_deg": 0.0, "speed": 0.0}
    data = {"preset": "paper-data", "level": level, "initial_state": state,
            "obstacles": [{"x": o[0], "y": o[1], "radius": o[2]} for o in obstacles], **extra}
    return load_scenario(data)


@pytest.fixture
def ring_world():
    """Three UAVs 80 m from a target at the arena centre, flying tangentially (CCW), no obstacles."""
    angles = np.deg2rad([0.0, 120.0, 240.0])
    uavs = [(500 + 80 * np.cos(a), 500 + 80 * np.sin(a), np.rad2deg(a) + 90.0, 20.0) for a in angles]
    world = VecWorld(fixed_scenario(uavs, (500.0, 500.0), capture_steps=5), 1)
    world.reset()
    return world
