import numpy as np
import pytest

from harness.world.rules import laser_directions, laser_ranges
from harness.world.scenario import Scenario, resolve_params

P = resolve_params(Scenario(preset="paper-data", level=1))  # L = 200 m, 1000 x 1000 arena


def read(x, y, obstacles=()):
    obs = np.array(obstacles, float).reshape(1, -1, 3)
    return laser_ranges(np.array([[[x, y]]], float), obs, P)[0, 0]


def test_directions_are_world_frame_starting_along_x():
    d = laser_directions(16)
    np.testing.assert_allclose(d[0], [1, 0])
    np.testing.assert_allclose(d[4], [0, 1], atol=1e-12)
    np.testing.assert_allclose(d[8], [-1, 0], atol=1e-12)


def test_open_space_reads_full_range():
    np.testing.assert_allclose(read(500, 500), 200.0)


def test_walls():
    r = read(100.0, 950.0)
    assert r[8] == pytest.approx(100.0)  # -x: wall x = 0
    assert r[4] == pytest.approx(50.0)  # +y: wall y = H
    assert r[2] == pytest.approx(50.0 / np.cos(np.pi / 4))  # 45 deg: y = H first
    assert r[0] == pytest.approx(200.0)  # +x: out of range
    assert r[12] == pytest.approx(200.0)


def test_obstacle_ahead_and_behind():
    r = read(500, 500, [(600, 500, 50)])
    assert r[0] == pytest.approx(50.0)  # surface at x = 550
    assert r[8] == pytest.approx(200.0)  # behind the sensor: not seen
    # Beam at 22.5 deg: chord through the circle, hand-solved.
    u = np.array([np.cos(np.pi / 8), np.sin(np.pi / 8)])
    b = 100 * u[0]
    expected = b - np.sqrt(b * b - (100**2 - 50**2))
    assert r[1] == pytest.approx(expected)


def test_obstacle_beyond_range_and_nearest_wins():
    assert read(500, 500, [(760, 500, 50)])[0] == pytest.approx(200.0)  # surface at 210 m
    assert read(500, 500, [(700, 500, 50), (580, 500, 20)])[0] == pytest.approx(60.0)


def test_beam_starting_inside_an_obstacle_reads_zero():
    np.testing.assert_array_equal(read(500, 500, [(510, 500, 40)]), 0.0)


def test_sensor_outside_the_arena_reads_zero():
    np.testing.assert_array_equal(read(-1.0, 500), 0.0)


def brute_force(x, y, obstacles, steps=40000):
    """March along each beam in 5 mm steps: the reference for the closed form."""
    t = np.linspace(0.0, P.laser_range, steps + 1)
    out = []
    for u in laser_directions(16):
        px, py = x + t * u[0], y + t * u[1]
        blocked = (px < 0) | (px > P.arena_width) | (py < 0) | (py > P.arena_height)
        for ox, oy, r in obstacles:
            blocked |= (px - ox) ** 2 + (py - oy) ** 2 <= r * r
        out.append(t[np.argmax(blocked)] if blocked.any() else P.laser_range)
    return np.array(out)


def test_closed_form_matches_ray_marching_on_random_geometry():
    rng = np.random.default_rng(7)
    for _ in range(5):
        obstacles = np.column_stack((rng.uniform(0, 1000, 4), rng.uniform(0, 1000, 4), rng.uniform(40, 80, 4)))
        while True:
            x, y = rng.uniform(0, 1000, 2)
            if all(np.hypot(x - ox, y - oy) > r for ox, oy, r in obstacles):
                break
        np.testing.assert_allclose(read(x, y, obstacles), brute_force(x, y, obstacles), atol=0.01)


def test_batched_call_matches_single_calls():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 1000, (5, 4, 2))
    obstacles = np.concatenate((rng.uniform(100, 900, (5, 4, 2)), rng.uniform(40, 80, (5, 4, 1))), axis=-1)
    batched = laser_ranges(pos, obstacles, P)
    for n in range(5):
        for a in range(4):
            single = laser_ranges(pos[n:n + 1, a:a + 1], obstacles[n:n + 1], P)[0, 0]
            np.testing.assert_array_equal(batched[n, a], single)
