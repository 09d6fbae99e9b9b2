import numpy as np
import pytest

from harness.analysis.turn_sweep import pointmass_turn_sweep
from harness.dynamics.pointmass import pointmass_step
from harness.world.scenario import Scenario, resolve_params

PARAMS = resolve_params(Scenario(preset="paper-data", level=0))


def step(vel, accel):
    return pointmass_step(np.zeros((1, 2)), np.array([vel], float), np.array([accel], float), PARAMS)


def test_speed_saturates_at_v_max_and_keeps_direction():
    pos, vel = step([31.0, 0.0], [2.4, 0.0])  # 31 + 1.2 = 32.2 -> 32
    np.testing.assert_allclose(vel, [[32.0, 0.0]])
    np.testing.assert_allclose(pos, [[16.0, 0.0]])  # p(t+1) = p(t) + v(t+1) dt


def test_speed_saturates_at_v_min():
    _, vel = step([0.0, 20.5], [-2.4, 0.0])  # 20.5 - 1.2 = 19.3 -> 20, still along +y
    np.testing.assert_allclose(vel, [[0.0, 20.0]], atol=1e-12)


def test_saturation_acts_on_the_magnitude_of_the_sum():
    # Direction of v + a dt is kept, magnitude clipped: 32 along x plus 5 along y.
    _, vel = step([32.0, 0.0], [0.0, 10.0])
    expected = np.array([32.0, 5.0]) / np.hypot(32.0, 5.0) * 32.0
    np.testing.assert_allclose(vel[0], expected)


def test_positive_ay_turns_left():
    _, vel = step([20.0, 0.0], [0.0, 10.0])
    assert vel[0, 1] > 0.0  # heading +x, a_y > 0 -> counter-clockwise


def test_accel_is_in_the_trajectory_frame():
    # Heading +y: a_x along +y, a_y (left) along -x.
    _, vel = step([0.0, 25.0], [2.0, 4.0])
    np.testing.assert_allclose(vel[0], [-2.0, 26.0])


@pytest.mark.parametrize("speed", [20.0, 25.0, 32.0])
@pytest.mark.parametrize("ay", [2.5, 10.0])
def test_turn_radius_within_one_percent_of_v2_over_ay(speed, ay):
    (row,) = pointmass_turn_sweep(PARAMS, [speed], [ay])
    assert not row["saturated"]
    assert abs(row["speed_flown"] - speed) < 1e-6
    assert abs(row["radius"] - speed**2 / ay) / (speed**2 / ay) < 0.01


def test_turn_sweep_reports_saturation_beyond_ay_max():
    table = resolve_params(Scenario(preset="paper-table", level=0))
    (row,) = pointmass_turn_sweep(table, [20.0], [10.0])
    assert row["saturated"] and row["ay_flown"] == 2.5
    assert row["radius"] == pytest.approx(160.0, rel=0.01)  # what paper-table can really fly
