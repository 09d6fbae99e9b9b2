"""The published trajectories against the point-mass model and the two presets.

The paper's logged flights (``../shared/paper-data/result.xlsx``) must be reproducible by the
``paper-data`` preset and impossible under ``paper-table``: that is why both presets exist.
"""

from pathlib import Path

import numpy as np
import pytest

from harness.dynamics.pointmass import pointmass_step
from harness.world.scenario import Scenario, resolve_params

PAPER_DATA = Path(__file__).resolve().parents[2] / "shared" / "paper-data"
RESULT = PAPER_DATA / "result.xlsx"
pytestmark = pytest.mark.skipif(not RESULT.is_file(), reason="../shared/paper-data is not beside the checkout")


def trajectories():
    openpyxl = pytest.importorskip("openpyxl")
    book = openpyxl.load_workbook(RESULT, read_only=True, data_only=True)
    for level in range(4):
        rows = list(book[f"Level{level}"].iter_rows(values_only=True))
        header, data = rows[0], np.array([[np.nan if v is None else v for v in r[:28]] for r in rows[1:]], float)
        column = {name: k for k, name in enumerate(header[:28])}
        for agent in range(3):
            pos = data[:, [column[f"x_agent{agent}"], column[f"y_agent{agent}"]]]
            vel = data[:, [column[f"vx_agent{agent}"], column[f"vy_agent{agent}"]]]
            keep = ~np.isnan(pos).any(axis=1)
            yield level, agent, pos[keep], vel[keep]


def max_turn_per_step(params):
    """Largest heading change one step can make: full a_y while braking at a_x_max, at V_min."""
    return np.arctan2(params.ay_max * params.dt, params.v_min - params.ax_max * params.dt)


def test_logged_flights_follow_the_point_mass_update_and_speed_limits():
    for level, agent, pos, vel in trajectories():
        # p(t+1) = p(t) + v(t+1) dt, as the paper's update (and ours) says.
        np.testing.assert_allclose(pos[1:] - pos[:-1], vel[1:] * 0.5, atol=1e-6)
        speed = np.linalg.norm(vel, axis=1)
        assert speed.min() >= 20.0 - 1e-6 and speed.max() <= 32.0 + 1e-6


def test_logged_turns_need_paper_data_limits_not_table_1():
    data = resolve_params(Scenario(preset="paper-data"))
    table = resolve_params(Scenario(preset="paper-table"))
    largest = 0.0
    for level, agent, pos, vel in trajectories():
        heading = np.unwrap(np.arctan2(vel[1:, 1], vel[1:, 0]))
        largest = max(largest, np.abs(np.diff(heading)).max())
    assert largest <= max_turn_per_step(data) + 1e-6  # flyable with a_y_max = 10
    assert largest > 3 * max_turn_per_step(table)  # far beyond a_y_max = 2.5


def test_point_mass_reproduces_a_logged_step():
    """One logged step, re-flown: the acceleration implied by the log is within the paper-data limits."""
    params = resolve_params(Scenario(preset="paper-data"))
    for level, agent, pos, vel in trajectories():
        v0, v1 = vel[1], vel[2]
        tangent = v0 / np.linalg.norm(v0)
        normal = np.array([-tangent[1], tangent[0]])
        change = (v1 - v0) / 0.5
        ax, ay = change @ tangent, change @ normal
        if abs(ax) <= params.ax_max and abs(ay) <= params.ay_max and np.linalg.norm(v0 + change * 0.5) >= 20.0:
            new_pos, new_vel = pointmass_step(pos[1], v0, np.array([ax, ay]), params)
            np.testing.assert_allclose(new_vel, v1, atol=1e-6)
            np.testing.assert_allclose(new_pos, pos[2], atol=1e-5)
            return
    pytest.fail("no logged step inside the limits without saturation")


def logged_target_speeds(level):
    """The multirotor's speed at each logged step of a level's trajectory, the first (initial) row left out."""
    openpyxl = pytest.importorskip("openpyxl")
    book = openpyxl.load_workbook(RESULT, read_only=True, data_only=True)
    rows = list(book[f"Level{level}"].iter_rows(values_only=True))
    header = list(rows[0])
    vx, vy = header.index("vx_agent3"), header.index("vy_agent3")
    return np.array([np.hypot(r[vx], r[vy]) for r in rows[2:] if r[vx] is not None], float)


@pytest.mark.parametrize("level, limit, median", [(2, 10.0, 5.3), (3, 15.0, 5.6)])
def test_logged_target_runs_well_below_its_speed_limit(level, limit, median):
    """The paper's target does not flee flat out: the medians the README quotes ("How hard the target runs")."""
    speeds = logged_target_speeds(level)
    assert len(speeds) > 50
    assert speeds.max() <= limit + 1e-6
    assert np.median(speeds) == pytest.approx(median, abs=0.05)
    assert np.median(speeds) < 0.6 * limit
