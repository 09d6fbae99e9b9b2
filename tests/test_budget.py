"""The loss budget: its two backends (the point mass in continuous time, the ideal aircraft of an
airframe), the chain's paired steps, the roll authority they read, and who flies against whom."""

import json
import math

import numpy as np
import pytest

from harness.dynamics import make_backend
from harness.dynamics.ideal import SUBSTEPS, time_optimal_bank
from harness.world.scenario import load_scenario, resolve_params


def _fly(name: str, commands, speed: float = 25.0):
    scenario = load_scenario("level1")
    params = resolve_params(scenario)
    fleet = make_backend(name, params, 1, scenario)
    pos = np.array([[[100.0, 100.0], [300.0, 100.0], [500.0, 100.0]]])
    vel = np.array([[[speed, 0.0]] * 3])
    fleet.reset(np.array([0]), pos, vel, seeds=[1])
    path = [(pos.copy(), vel.copy())]
    for ax, ay in commands:
        accel = np.zeros((1, 3, 2))
        accel[..., 0], accel[..., 1] = ax, ay
        pos, vel = fleet.step(pos, vel, accel, np.array([True]))
        path.append((pos.copy(), vel.copy()))
    return fleet, params, path


def test_the_continuous_point_mass_turns_on_the_circle_its_command_gives():
    """A held a_y at constant speed: every position on the circle of radius V^2 / a_y (to the
    integration's precision), where the paper's one explicit update per step cuts inside it."""
    from harness.dynamics.pointmass import hold_speed_ax

    speed, ay = 25.0, 5.0
    ax = hold_speed_ax(speed, ay, 0.5)  # the a_x that keeps the point mass's next speed at V
    for name, tolerance in (("continuous", 0.05), ("pointmass", None)):
        _, params, path = _fly(name, [(ax, ay)] * 40, speed)
        radius = speed**2 / ay
        centre = np.array([100.0, 100.0 + radius])  # a positive a_y turns left (counter-clockwise)
        distances = [np.linalg.norm(p[0, 0] - centre) for p, _ in path]
        if tolerance is not None:
            assert max(abs(d - radius) for d in distances) < tolerance
            assert all(abs(np.linalg.norm(v[0, 0]) - speed) < 1e-9 for _, v in path)
        else:
            assert max(abs(d - radius) for d in distances) > 1.0


def test_the_ideal_aircraft_rolls_within_the_airframes_authority_and_turns_coordinated():
    """The bank moves toward atan(a_y,c / g) no faster than the airframe's measured roll rate, reaches
    it and holds it; the path's a_y is then g tan(bank) (the turn on its circle)."""
    from harness.airframe.facts import roll_authority
    from harness.airframe.model import G

    scenario = load_scenario("level1")
    params = resolve_params(scenario)
    fleet = make_backend("ideal", params, 1, scenario)
    pos, vel = np.array([[[100.0, 100.0]] * 3]), np.array([[[25.0, 0.0]] * 3])
    fleet.reset(np.array([0]), pos, vel)
    authority = roll_authority("aerosonde-uav")
    fastest = math.radians(max(row["roll_rate_deg_s"] for row in authority))
    steepest = math.radians(max(row["roll_accel_deg_s2"] for row in authority))
    substep_rates = []
    lateral = fleet.lateral

    def watched(ay_cmd, speed, h):  # every substep's bank rate, and its change
        before = fleet._rate.copy()
        out = lateral(ay_cmd, speed, h)
        substep_rates.append((float(np.abs(fleet._rate).max()), float(np.abs(fleet._rate - before).max()) / h))
        return out

    fleet.lateral = watched
    banks = []
    for ay in [10.0] * 4 + [-10.0] * 4:
        accel = np.zeros((1, 3, 2))
        accel[..., 1] = ay
        pos, vel = fleet.step(pos, vel, accel, np.array([True]))
        banks.append(float(fleet.bank[0, 0]))
    target = math.atan(10.0 / G)
    assert banks[3] == pytest.approx(target, abs=1e-3) and banks[-1] == pytest.approx(-target, abs=1e-3)
    assert max(r for r, _ in substep_rates) <= fastest + 1e-9
    assert max(a for _, a in substep_rates) <= steepest + 1e-6
    assert max(r for r, _ in substep_rates) > 0.9 * math.radians(min(row["roll_rate_deg_s"] for row in authority))
    assert fleet.bank_rate[0, 0] == pytest.approx(0.0, abs=1e-6)
    # an environment that does not step keeps its state
    frozen = (fleet.bank.copy(), fleet.bank_rate.copy())
    accel = np.zeros((1, 3, 2))
    accel[..., 1] = 10.0
    fleet.step(pos, vel, accel, np.array([False]))
    assert np.array_equal(fleet.bank, frozen[0]) and np.array_equal(fleet.bank_rate, frozen[1])


def test_time_optimal_bank_reaches_any_target_within_its_limits_overshooting_by_less_than_a_step():
    h = 0.5 / SUBSTEPS
    for target in (0.01, 0.2, 0.8, -0.8):
        bank, rate, path = np.array(0.0), np.array(0.0), []
        for _ in range(200):
            new_bank, new_rate = time_optimal_bank(bank, rate, np.array(target), np.array(2.0), np.array(15.0), h)
            assert abs(new_rate) <= 2.0 + 1e-12 and abs(new_rate - rate) <= 15.0 * h + 1e-12
            bank, rate = new_bank, new_rate
            path.append(float(bank))
        assert path[-1] == pytest.approx(target, abs=1e-9)
        assert max(abs(b) for b in path) <= abs(target) + 15.0 * h * h  # less than one step's acceleration
        reached = next(k for k, b in enumerate(path) if abs(b - target) < 1e-6)
        ideal = 2.0 * math.sqrt(abs(target) / 15.0) if abs(target) < 2.0**2 / 15.0 else abs(target) / 2.0 + 2.0 / 15.0
        assert reached * h <= ideal + 4 * h  # the continuous time-optimal manoeuvre's duration, to a few steps


def test_the_budget_steps_are_the_chains_paired_differences_and_the_total_pairs_its_ends():
    from harness.analysis.validate import BUDGET_CHAIN, loss_budget, paired_success

    rng = np.random.default_rng(3)
    flown = {}
    for j, backend in enumerate(BUDGET_CHAIN):
        flown[backend] = [{"seed": s, "episode": s, "success@1": bool(rng.random() < 0.9 - 0.1 * j),
                           "success@5": bool(rng.random() < 0.8 - 0.1 * j), "success@10": bool(rng.random() < 0.7 - 0.1 * j),
                           "steps": int(rng.integers(10, 100)), "failure_cause": None, "final_positions": [s, j]}
                          for s in range(200)]
    budget = loss_budget(flown)
    assert budget["chain"] == list(BUDGET_CHAIN)
    assert [(s["from"], s["to"]) for s in budget["steps"]] == list(zip(BUDGET_CHAIN, BUDGET_CHAIN[1:]))
    for step in budget["steps"]:
        assert step["success@10"] == paired_success(flown[step["from"]], flown[step["to"]], 10,
                                                    names=(step["from"], step["to"]))
        assert step["meaning"]
    for k in (1, 5, 10):  # the total pairs the chain's ends
        assert budget["total"][f"success@{k}"] == paired_success(flown["pointmass"], flown["jsbsim"], k,
                                                                 names=("pointmass", "jsbsim"))
    partial = loss_budget({b: flown[b] for b in ("pointmass", "continuous", "jsbsim")})
    assert [(s["from"], s["to"]) for s in partial["steps"]] == [("pointmass", "continuous"), ("continuous", "jsbsim")]


def test_the_roll_authority_is_read_from_airframe_json_and_refused_when_missing(tmp_path):
    import shutil

    from harness.airframe.facts import roll_authority
    from harness.airframe.folder import AircraftError
    from harness.paths import data_dir

    rows = roll_authority("aerosonde-uav")
    assert [r["speed"] for r in rows] == [20.0, 24.0, 28.0, 32.0]
    assert all(r["roll_rate_deg_s"] > 50 and r["roll_accel_deg_s2"] > r["roll_rate_deg_s"] for r in rows)
    folder = tmp_path / "aerosonde-uav"
    shutil.copytree(data_dir("aircraft") / "aerosonde-uav", folder)
    facts = json.loads((folder / "airframe.json").read_text())
    facts["roll_authority"][1]["roll_rate_deg_s"] = "fast"
    (folder / "airframe.json").write_text(json.dumps(facts))
    with pytest.raises(AircraftError, match=r"airframe.json: roll_authority\[1\].roll_rate_deg_s"):
        roll_authority(folder)
    del facts["roll_authority"]
    (folder / "airframe.json").write_text(json.dumps(facts))
    with pytest.raises(AircraftError, match="roll_authority: missing; `harness aircraft prepare`"):
        roll_authority(folder)


def test_the_envelope_is_checked_at_the_scenarios_speeds_on_the_airframes_grid():
    from harness.airframe.envelope import envelope_speeds, sweep_speeds

    scenario = load_scenario("level1")
    assert envelope_speeds(scenario) == [20.0, 24.0, 28.0, 32.0]
    assert sweep_speeds(scenario) == [20.0, 26.0, 32.0]
    narrow = scenario.model_copy(update={"params": scenario.params.model_copy(update={"v_min": 22.0, "v_max": 30.0})})
    assert envelope_speeds(narrow) == [22.0, 24.0, 28.0, 30.0]


def test_a_learned_target_flies_for_pursuers_of_another_layout():
    """The observation layout is each agent's: the transfer policy's pursuers (paper+actuator) against
    maddpg-cl's learned target (whose observation is the same in both layouts)."""
    from harness.rollout.matchup import build_matchup

    matchup = build_matchup(load_scenario("level2"), "policies/maddpg-cl-transfer", {}, None, "policies/maddpg-cl")
    assert matchup.target_policy == "maddpg-cl"
    assert matchup.scenario.params.observation == "paper+actuator"
    from harness.policies.actors import load_policy

    own = load_policy("policies/maddpg-cl", load_scenario("level2"))
    theirs = load_policy("policies/maddpg-cl-transfer", matchup.scenario)
    obs = np.random.default_rng(0).random((5, 23)).astype(np.float32)  # the target's observation
    assert np.array_equal(matchup.bundle.target.act(obs), own.target.act(obs))
    assert not np.array_equal(matchup.bundle.target.act(obs), theirs.target.act(obs))
