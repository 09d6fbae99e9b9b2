"""The paper's rules on hand-made states: capture, collisions and their causes, rewards, observations."""

import numpy as np
import pytest
from conftest import fixed_scenario

from harness.world.rules import CAUSE, VecWorld, encirclement_ratio
from harness.world.scenario import Scenario

HOLD = np.zeros((1, 3, 2))
STILL = np.zeros((1, 2))


def orbit_action(world):
    """Hold a CCW 80 m orbit around a stationary target at V_min (a_y = V^2 / R, speed held)."""
    p = world.params
    ay = 20.0**2 / 80.0
    ax = (np.sqrt(20.0**2 - (ay * p.dt) ** 2) - 20.0) / p.dt
    return np.tile([ax / p.ax_max, ay / p.ay_max], (1, 3, 1))


def test_capture_counter_counts_and_success_at_k(ring_world):
    w = ring_world
    for k in range(1, 6):
        r = w.step(orbit_action(w), STILL)
        assert r.capture[0] and r.capture_run[0] == k
    assert r.done[0] and r.cause[0] == CAUSE["success"] and w.success[0]


def test_capture_counter_resets_when_one_uav_leaves(ring_world):
    w = ring_world
    w.step(orbit_action(w), STILL)
    w.step(orbit_action(w), STILL)
    assert w.capture_run[0] == 2
    w.uav_pos[0, 1] = [500.0, 500.0 + 130.0]  # uav_1 now 130 m away, beyond r_cap = 120
    w.uav_vel[0, 1] = [20.0, 0.0]
    r = w.step(orbit_action(w), STILL)
    assert not r.capture[0] and r.capture_run[0] == 0 and w.best_run[0] == 2
    assert not r.done[0]


def test_enclosure_option_requires_target_inside_triangle():
    # All three within r_cap but on one side of the target.
    uavs = [(560.0, 450.0, 90.0, 20.0), (560.0, 550.0, 90.0, 20.0), (600.0, 500.0, 90.0, 20.0)]
    plain = VecWorld(fixed_scenario(uavs, (500.0, 500.0)), 1)
    strict = VecWorld(fixed_scenario(uavs, (500.0, 500.0), require_enclosure=True), 1)
    for w in (plain, strict):
        w.reset()
    distance = plain._target_distances()
    assert plain.capture_condition(distance)[0]
    assert not strict.capture_condition(distance)[0]


@pytest.mark.parametrize("cause, uavs, target, obstacles", [
    # uav_0 flies into an obstacle surface (r_safe 10 m)
    ("obstacle", [(385.0, 500.0, 0.0, 20.0), (200.0, 200.0, 90.0, 20.0), (200.0, 800.0, 270.0, 20.0)],
     (800.0, 500.0), [(450.0, 500.0, 50.0)]),
    # uav_1 reaches the wall band (x > W - r_safe)
    ("wall", [(200.0, 200.0, 90.0, 20.0), (985.0, 500.0, 0.0, 20.0), (200.0, 800.0, 270.0, 20.0)],
     (500.0, 500.0), []),
    # uav_0 and uav_1 head-on, 25 m apart
    ("teammate", [(300.0, 500.0, 0.0, 20.0), (325.0, 500.0, 180.0, 20.0), (200.0, 800.0, 270.0, 20.0)],
     (800.0, 800.0), []),
    # uav_2 runs into the target
    ("target", [(200.0, 200.0, 90.0, 20.0), (200.0, 800.0, 270.0, 20.0), (490.0, 500.0, 0.0, 20.0)],
     (505.0, 500.0), []),
])
def test_collision_causes(cause, uavs, target, obstacles):
    w = VecWorld(fixed_scenario(uavs, target, obstacles, level=1), 1)
    w.reset()
    r = w.step(HOLD, STILL)
    assert r.done[0] and r.cause[0] == CAUSE[cause]
    assert not w.success[0]
    collided = w.collisions()[0] > 0
    assert collided.any()
    # The colliding UAVs pay mu_c = 60 on top of a dense reward that stays within a few units.
    assert (r.reward_uav[0][collided] < -59.0).all() and (r.reward_uav[0][~collided] > -2.0).all()
    # The paper's sum: dense - mu_c, not -mu_c instead of the dense reward. The same step without the
    # penalty gives each collider its dense reward (not zero), and mu_c is exactly the difference.
    free = VecWorld(fixed_scenario(uavs, target, obstacles, level=1, params={"rewards": {"mu_c": 0.0}}), 1)
    free.reset()
    dense = free.step(HOLD, STILL).reward_uav[0]
    assert (dense[collided] != 0.0).all()
    assert r.reward_uav[0][collided] == pytest.approx(dense[collided] - 60.0)
    assert r.reward_uav[0][~collided] == pytest.approx(dense[~collided])


def test_obstacle_wins_when_two_causes_coincide():
    # uav_0 hits an obstacle while uav_1 hits the wall in the same step.
    uavs = [(385.0, 500.0, 0.0, 20.0), (985.0, 300.0, 0.0, 20.0), (200.0, 800.0, 270.0, 20.0)]
    w = VecWorld(fixed_scenario(uavs, (800.0, 800.0), [(450.0, 500.0, 50.0)], level=1), 1)
    w.reset()
    assert w.step(HOLD, STILL).cause[0] == CAUSE["obstacle"]


def test_timeout_at_max_steps():
    uavs = [(200.0, 300.0, 0.0, 20.0), (200.0, 500.0, 0.0, 20.0), (200.0, 700.0, 0.0, 20.0)]
    scenario = fixed_scenario(uavs, (900.0, 500.0), params={"max_steps": 3})
    w = VecWorld(scenario, 1)
    w.reset()
    causes = [int(w.step(HOLD, STILL).cause[0]) for _ in range(3)]
    assert causes == [0, 0, CAUSE["timeout"]] and w.done[0]


def test_finished_env_stays_frozen():
    uavs = [(385.0, 500.0, 0.0, 20.0), (200.0, 200.0, 90.0, 20.0), (200.0, 800.0, 270.0, 20.0)]
    w = VecWorld(fixed_scenario(uavs, (800.0, 500.0), [(450.0, 500.0, 50.0)], level=1), 1)
    w.reset()
    w.step(HOLD, STILL)
    before = w.uav_pos.copy()
    r = w.step(HOLD, STILL)
    np.testing.assert_array_equal(w.uav_pos, before)
    assert not r.done[0] and r.reward_uav.sum() == 0.0


def test_encirclement_ratio():
    tri = np.array([[[0.0, 0.0], [100.0, 0.0], [0.0, 100.0]]])
    assert encirclement_ratio(tri, np.array([[20.0, 20.0]]))[0] == pytest.approx(1.0)
    # Outside: S0 = 5000; S1 + S2 + S3 for (100, 100) = 5000 + 5000 + 5000
    assert encirclement_ratio(tri, np.array([[100.0, 100.0]]))[0] == pytest.approx(1.0 / 3.0)


SHAPED = {"rewards": {"forms": "shaped"}}


def test_paper_dense_reward_terms_by_hand():
    """Section 3.3 as written: r_d = 1 - clip(2d/D, 0, 1), r_t = -1 a step, with the paper's coefficients."""
    uavs = [(400.0, 500.0, 0.0, 20.0), (600.0, 500.0, 180.0, 20.0), (500.0, 700.0, 270.0, 20.0)]
    w = VecWorld(fixed_scenario(uavs, (500.0, 500.0)), 1)
    w.reset()
    assert w.params.rewards.forms == "paper"  # the default
    distance = np.array([[100.0, 100.0, 900.0]])
    prev = np.array([[110.0, 100.0, 890.0]])
    got = w.dense_pursuer_reward(distance, prev, np.array([25]))[0]
    diag = np.hypot(1000.0, 1000.0)  # 1414.21 m
    # mu_d 0.1, mu_dd 0.1 per V_max dt = 16 m, mu_enc 0.1 (ratio 1: the target lies on an edge),
    # mu_t 0.3 every step whatever t, mu_suc 0.5 within r_cap = 120 m (level 0)
    r_d_near = 1.0 - 2.0 * 100.0 / diag  # 0.858579
    expected = [0.1 * r_d_near + 0.1 * 10 / 16 + 0.1 - 0.3 + 0.5,
                0.1 * r_d_near + 0.0 + 0.1 - 0.3 + 0.5,
                0.1 * 0.0 - 0.1 * 10 / 16 + 0.1 - 0.3 + 0.0]  # 2 * 900 > D: r_d clipped to 0
    np.testing.assert_allclose(got, expected)
    np.testing.assert_allclose(got, [0.448358, 0.385858, -0.2625], atol=5e-7)
    later = w.dense_pursuer_reward(distance, prev, np.array([90]))[0]
    np.testing.assert_array_equal(later, got)  # the paper's time penalty does not ramp


def test_paper_target_reward_terms_by_hand():
    """r_cen = 1 - clip(2 d_centre / D, 0, 1), r_cap = the pursuers' mean closing rate, mu_c 5."""
    w = VecWorld(Scenario(level=2), 1)
    w.reset()
    w.target_pos[0] = (800.0, 900.0)  # 500 m from the centre (500, 500)
    distance = np.array([[100.0, 150.0, 500.0]])
    prev = np.array([[116.0, 150.0, 492.0]])  # closing 16, 0 and -8 m: r_dd 1, 0, -0.5
    r_cen = 1.0 - 2.0 * 500.0 / np.hypot(1000.0, 1000.0)  # 0.292893
    r_cap = (1.0 + 0.0 - 0.5) / 3.0
    got = w.target_reward(distance, prev, np.array([True]), np.array([False]))[0]
    assert got == pytest.approx(1.0 * r_cen - 1.0 * r_cap)  # a capture step alone costs nothing extra
    assert got == pytest.approx(0.126227, abs=5e-7)
    refused = w.target_reward(distance, prev, np.array([False]), np.array([True]))[0]
    assert refused == pytest.approx(r_cen - r_cap - 5.0)
    rammed = np.array([[w.params.safe_radius - 1.0, 150.0, 500.0]])
    struck = w.target_reward(rammed, prev, np.array([False]), np.array([True]))[0]
    r_cap_rammed = ((116.0 - 9.0) / 16.0 + 0.0 - 0.5) / 3.0
    assert struck == pytest.approx(r_cen - r_cap_rammed - 5.0)  # one collision penalty a step


def test_target_kinematics_paper_clips_each_axis():
    """Eq. 5: each axis of the multirotor's acceleration limited alike; norm-clip limits the length."""
    from harness.world.rules import target_acceleration

    action = np.array([[1.0, 1.0], [2.0, -0.5]])
    paper = target_acceleration(action, VecWorld(Scenario(level=3), 1).params)
    np.testing.assert_allclose(paper, [[3.0, 3.0], [3.0, -1.5]])
    norm = target_acceleration(action, VecWorld(Scenario(level=3, params={"target_kinematics": "norm-clip"}), 1).params)
    np.testing.assert_allclose(norm, [[3.0 / np.sqrt(2), 3.0 / np.sqrt(2)], [3.0 * 2 / np.sqrt(5), -3.0 / np.sqrt(5)]])


def test_target_kinematics_logged_moves_as_the_papers_log():
    """``logged``: the paper's per-axis acceleration and speed limit, and the position update its
    logged target follows, p(t+1) = p(t) + (v(t) + 2 v(t+1)) dt; ``paper`` moves by v(t+1) dt."""
    from harness.world.rules import target_step

    pos, vel = np.array([[500.0, 500.0]]), np.array([[4.0, -2.0]])
    action, obstacles = np.array([[1.0, 1.0]]), np.zeros((1, 0, 3))
    for kinematics, weights in (("paper", (0.0, 1.0)), ("logged", (1.0, 2.0))):
        params = VecWorld(Scenario(level=3, params={"target_kinematics": kinematics}), 1).params
        new_pos, new_vel, blocked, accel = target_step(pos, vel, action, obstacles, params)
        np.testing.assert_allclose(accel, [[3.0, 3.0]])
        np.testing.assert_allclose(new_vel, [[5.5, -0.5]])
        np.testing.assert_allclose(new_pos, pos + (weights[0] * vel + weights[1] * new_vel) * params.dt)
        assert not blocked.any()


def test_dense_reward_terms_by_hand():
    """Each term of the pursuers' dense reward (the shaped forms) against a hand computation."""
    uavs = [(400.0, 500.0, 0.0, 20.0), (600.0, 500.0, 180.0, 20.0), (500.0, 700.0, 270.0, 20.0)]
    w = VecWorld(fixed_scenario(uavs, (500.0, 500.0), params=SHAPED), 1)
    w.reset()
    p, rw = w.params, w.params.rewards
    distance = np.array([[100.0, 100.0, 200.0]])
    prev = np.array([[110.0, 100.0, 190.0]])
    steps = np.array([25])
    got = w.dense_pursuer_reward(distance, prev, steps)[0]
    diag = np.hypot(1000.0, 1000.0)
    ratio = 1.0  # target (500, 500) lies on the edge uav_0-uav_1 of the triangle
    time = -rw.mu_t * 25 / p.max_steps
    expected = np.array([
        -rw.mu_d * 100 / diag + rw.mu_dd * 10 / 16.0 + rw.mu_enc * ratio + time + rw.mu_suc,
        -rw.mu_d * 100 / diag + 0.0 + rw.mu_enc * ratio + time + rw.mu_suc,
        -rw.mu_d * 200 / diag - rw.mu_dd * 10 / 16.0 + rw.mu_enc * ratio + time + 0.0,  # 200 m > r_cap
    ])
    np.testing.assert_allclose(got, expected)


def test_terminal_reward_formula():
    w = VecWorld(Scenario(level=0), 1)
    gamma, comp = w.params.rewards.gamma, w.params.rewards.mu_comp
    dense = np.array([[0.5, 0.5, 0.5]])
    at_horizon = w.terminal_reward(dense, np.array([w.params.max_steps]))
    np.testing.assert_allclose(at_horizon, comp)  # T = 0: just R_sparse
    early = w.terminal_reward(dense, np.array([w.params.max_steps - 10]))
    np.testing.assert_allclose(early, gamma**10 * comp + (1 - gamma**10) / (1 - gamma) * 0.5)


def test_success_step_pays_dense_plus_terminal(ring_world):
    w = ring_world
    for _ in range(4):
        w.step(orbit_action(w), STILL)
    prev, steps = w.prev_distance.copy(), w.steps + 1
    r = w.step(orbit_action(w), STILL)
    assert r.cause[0] == CAUSE["success"]
    dense = w.dense_pursuer_reward(w._target_distances(), prev, steps)
    np.testing.assert_allclose(r.reward_uav, dense + w.terminal_reward(dense, steps))


def test_target_reward_terms():
    w = VecWorld(Scenario(level=2, params=SHAPED), 1)
    w.reset()
    rw, p = w.params.rewards, w.params
    distance = np.array([[100.0, 150.0, 500.0]])
    got = w.target_reward(distance, distance, np.array([True]), np.array([True]))[0]
    spread = min(np.mean([100.0, 150.0, 500.0]) / (2 * p.capture_radius), 1.0)
    assert got == pytest.approx(rw.target_mu_cen * spread - rw.target_mu_cap - rw.target_mu_c)
    free = w.target_reward(distance, distance, np.array([False]), np.array([False]))[0]
    assert free == pytest.approx(rw.target_mu_cen * spread)
    rammed = np.array([[p.safe_radius - 1.0, 150.0, 500.0]])  # a UAV inside r_safe: the target collides too
    got = w.target_reward(rammed, rammed, np.array([False]), np.array([False]))[0]
    spread = min(np.mean(rammed) / (2 * p.capture_radius), 1.0)
    assert got == pytest.approx(rw.target_mu_cen * spread - rw.target_mu_c)
    both = w.target_reward(rammed, rammed, np.array([False]), np.array([True]))[0]
    assert both == pytest.approx(got)  # one collision penalty a step, whatever it hit


def test_target_contact_cost_prices_being_struck_apart_from_refused_moves():
    priced = Scenario(level=2, params={"rewards": {"forms": "shaped", "target_mu_contact": 20.0}})
    w = VecWorld(priced, 1)
    w.reset()
    rw, p = w.params.rewards, w.params
    rammed = np.array([[p.safe_radius - 1.0, 150.0, 500.0]])
    spread = min(np.mean(rammed) / (2 * p.capture_radius), 1.0)
    struck = w.target_reward(rammed, rammed, np.array([False]), np.array([False]))[0]
    assert struck == pytest.approx(rw.target_mu_cen * spread - 20.0)
    both = w.target_reward(rammed, rammed, np.array([False]), np.array([True]))[0]
    assert both == pytest.approx(struck)  # still one penalty a step: the larger
    clear = np.array([[100.0, 150.0, 500.0]])
    spread = min(np.mean(clear) / (2 * p.capture_radius), 1.0)
    refused = w.target_reward(clear, clear, np.array([False]), np.array([True]))[0]
    assert refused == pytest.approx(rw.target_mu_cen * spread - rw.target_mu_c)  # walls keep target_mu_c
    with pytest.raises(ValueError, match="target_mu_contact"):
        Scenario(level=2, params={"rewards": {"target_mu_contact": -1.0}})


def test_a_uav_striking_the_target_costs_both():
    # uav_0 flies east into the stationary target 15 m ahead; the others orbit far away.
    uavs = [(485.0, 500.0, 0.0, 20.0), (200.0, 200.0, 0.0, 20.0), (800.0, 800.0, 180.0, 20.0)]
    w = VecWorld(fixed_scenario(uavs, (500.0, 500.0), [], level=2, params=SHAPED), 1)
    w.reset()
    r = w.step(HOLD, STILL)
    rw, p = w.params.rewards, w.params
    assert r.done[0] and r.cause[0] == CAUSE["target"]
    spread = min(w._target_distances()[0].mean() / (2 * p.capture_radius), 1.0)
    assert r.reward_target[0] == pytest.approx(rw.target_mu_cen * spread - rw.target_mu_c)
    assert r.reward_uav[0, 0] < -rw.mu_c / 2


def test_target_is_stopped_by_obstacles_and_speed_limited():
    uavs = [(200.0, 300.0, 0.0, 20.0), (200.0, 700.0, 0.0, 20.0), (700.0, 150.0, 0.0, 20.0)]
    w = VecWorld(fixed_scenario(uavs, (500.0, 500.0), [(580.0, 500.0, 60.0)], level=3), 1)
    w.reset()
    blocked_rewards = []
    for _ in range(30):
        before = w.target_pos[0].copy()
        r = w.step(np.tile([0.0, 0.3], (1, 3, 1)), np.array([[1.0, 0.0]]))  # UAVs circle, target pushes east
        assert not r.done[0]
        assert np.hypot(*w.target_vel[0]) <= w.params.target_speed_max + 1e-9
        if np.array_equal(before, w.target_pos[0]):
            blocked_rewards.append(r.reward_target[0])
    gap = np.hypot(*(w.target_pos[0] - [580.0, 500.0])) - 60.0
    assert gap >= w.params.safe_radius
    assert blocked_rewards and max(blocked_rewards) < 0.0  # refused moves are penalised (mu_c = 5)


def test_observation_layout_and_normalisation():
    uavs = [(100.0, 200.0, 90.0, 20.0), (300.0, 400.0, 0.0, 25.0), (500.0, 600.0, 180.0, 32.0)]
    w = VecWorld(fixed_scenario(uavs, (700.0, 200.0), [(100.0, 800.0, 50.0)], level=1), 1)
    obs_uav, obs_target = w.reset()
    assert obs_uav.shape == (1, 3, 26) and obs_target.shape == (1, 23)
    assert obs_uav.dtype == np.float32
    o = obs_uav[0, 0].astype(float)
    np.testing.assert_allclose(o[0:2], [0.1, 0.2], rtol=1e-6)
    np.testing.assert_allclose(o[2:4], [0.0, 20.0 / 32.0], atol=1e-6)
    np.testing.assert_allclose(o[4:8], [0.3, 0.4, 0.5, 0.6], rtol=1e-6)  # uav_1 then uav_2
    np.testing.assert_allclose(o[8], 600.0 / np.hypot(1000, 1000), rtol=1e-6)
    np.testing.assert_allclose(o[9], 0.0, atol=1e-7)  # target due east: bearing 0
    assert o[10] == pytest.approx(1.0)  # beam 0 (+x): 200 m free
    assert o[10 + 8] == pytest.approx(100.0 / 200.0)  # beam 8 (-x): wall at 100 m
    np.testing.assert_allclose(obs_uav[0, 1, 4:8], [0.1, 0.2, 0.5, 0.6], rtol=1e-6)  # uav_0 then uav_2
    np.testing.assert_allclose(obs_uav[0, 2, 9], np.arctan2(-400.0, 200.0) / np.pi, rtol=1e-6)
    t = obs_target[0].astype(float)
    np.testing.assert_allclose(t[0:4], [0.7, 0.2, 0.0, 0.0], atol=1e-6)
    d = np.hypot(700.0 - np.array([100.0, 300.0, 500.0]), 200.0 - np.array([200.0, 400.0, 600.0]))
    np.testing.assert_allclose(t[20:23], d / np.hypot(1000, 1000), rtol=1e-6)


def test_drawn_geometry_respects_level_ranges_and_clearances():
    w = VecWorld(Scenario(level=3), 200)
    w.reset()
    p = w.params
    lo, hi = (1000 - 920) / 2, (1000 + 920) / 2
    assert (w.uav_pos >= lo).all() and (w.uav_pos <= hi).all()
    np.testing.assert_allclose(np.linalg.norm(w.uav_vel, axis=-1), p.v_min)
    assert w.obstacles.shape == (200, 4, 3)
    assert ((w.obstacles[..., 2] >= 40.0) & (w.obstacles[..., 2] <= 80.0)).all()
    vehicles = np.concatenate((w.uav_pos, w.target_pos[:, None]), axis=1)
    gap = np.linalg.norm(vehicles[:, :, None] - w.obstacles[:, None, :, :2], axis=-1) - w.obstacles[:, None, :, 2]
    assert gap.min() >= p.safe_radius + p.obstacle_clearance
    # No episode starts in a collision.
    assert (w.collisions() == 0).all()
