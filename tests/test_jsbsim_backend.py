"""The JSBSim backend: turns flown by the autopilot, the design's outputs, episodes through the world."""

import json
import math
import re

import numpy as np
import pytest

from harness.world.scenario import JSBSimSettings, load_scenario, resolve_params

SWEEP = {}


def sweep():
    if not SWEEP:
        from harness.analysis.turn_sweep import jsbsim_turn_sweep

        SWEEP["rows"] = jsbsim_turn_sweep(JSBSimSettings(), [20.0, 25.0, 32.0], [2.5, 10.0])
    return SWEEP["rows"]


@pytest.mark.parametrize("index", range(6))
def test_turn_sweep_point_is_a_coordinated_level_turn(index):
    row = sweep()[index]
    assert abs(row["radius_error"]) < 0.05, row
    assert abs(row["bank_deg"] - row["bank_theory_deg"]) < 2.0, row
    assert abs(row["load_factor"] - 1.0 / math.cos(math.radians(row["bank_deg"]))) < 0.03, row
    assert abs(row["sideslip_deg"]) <= 1.0, row
    assert row["altitude_error_m"] <= 5.0, row
    assert row["stall_margin_deg"] > 0.0 and not row["saturated"], row
    # The a_y step response is reported (the fast roll-in transient overshoots; see design.md).
    assert 0.0 < row["rise_time_s"] < 2.0 and 0.0 <= row["overshoot_pct"] < 250.0


def test_velocity_bank_matches_euler_roll_at_zero_incidence():
    from harness.dynamics.jsbsim_fleet import velocity_bank_deg

    assert velocity_bank_deg(math.radians(30.0), 0.0, 1.0, 0.0, 0.0) == pytest.approx(30.0, abs=1e-9)
    # With incidence the lift vector banks less than the body in a level turn's attitude.
    assert velocity_bank_deg(math.radians(45.0), math.radians(7.0), 0.0, math.radians(10.0), 0.0) < 45.0


def test_arena_frame_round_trip_and_orientation():
    from harness.world.geodetic import ArenaFrame

    frame = ArenaFrame(40.0, -105.0, 300.0)
    lat, lon = frame.to_geodetic(1000.0, 500.0)
    assert lat > 40.0 and lon > -105.0  # +y is north, +x is east
    x, y = frame.to_arena(lat, lon)
    assert (x, y) == pytest.approx((1000.0, 500.0), abs=1e-6)
    assert (lat - 40.0) * 111_000 == pytest.approx(500.0, rel=0.01)


# Slow at both speeds (~9 s each, python-control's frequency responses): the default suite stays
# under 3 minutes; tests/test_autopilot_design.py checks the shipped design.json's margins.
@pytest.mark.slow
@pytest.mark.parametrize("speed", [20.0, 32.0])
def test_every_loop_meets_the_margins(speed):
    from harness.airframe.design import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG, design_copy, design_speed

    with design_copy("aerosonde-uav") as root:
        loops = design_speed("aerosonde-uav", speed, root)
    assert [loop.loop for loop in loops] == ["roll", "sideslip", "lateral_accel", "speed", "altitude"]
    for loop in loops:
        assert loop.gain_margin_db >= MIN_GAIN_MARGIN_DB and loop.phase_margin_deg >= MIN_PHASE_MARGIN_DEG, loop


@pytest.mark.slow  # the whole design, ~40 s
def test_shipped_gains_and_design_json_come_from_the_design():
    """The committed data file is what `harness autopilot design` writes today."""
    from harness.airframe.design import design_aircraft, gains_xml
    from harness.paths import data_dir

    folder = data_dir("aircraft") / "aerosonde-uav"
    design = design_aircraft("aerosonde-uav")
    command = "harness autopilot design --aircraft aerosonde-uav --speeds 20,24,28,32"
    fresh, shipped_xml = gains_xml(design, command), (folder / "Systems" / "autopilot-gains.xml").read_text()
    number = re.compile(r"-?\d+\.?\d*(?:[eE][-+]?\d+)?")
    assert number.sub("#", fresh) == number.sub("#", shipped_xml)  # same structure
    # Same numbers up to the last printed digits (LAPACK may round differently on another CPU).
    np.testing.assert_allclose([float(v) for v in number.findall(fresh)],
                               [float(v) for v in number.findall(shipped_xml)], rtol=1e-5, atol=1e-9)
    shipped = json.loads((folder / "design" / "design.json").read_text())
    rows = shipped["loops"]
    assert {(r["loop"], r["speed"]) for r in rows} == {(d.loop, d.speed) for d in design["loops"]}
    for row in rows:
        assert {"loop", "speed", "gain_margin_db", "phase_margin_deg", "bandwidth_rad_s"} <= set(row)
    assert shipped["all_margins_met"] is True


def test_episodes_through_the_jsbsim_backend_are_deterministic_and_succeed():
    from harness.policies.actors import load_policy
    from harness.rollout.runner import run_episodes

    scenario = load_scenario("level0")
    bundle = load_policy("scripted", scenario)
    # Two episodes the scripted pursuers capture on JSBSim (8 of the 10 from seed 100000 are: the
    # other two end in a target collision, which the point mass does not have).
    first = run_episodes(scenario, bundle, 2, seed=100004, backend="jsbsim")
    again = run_episodes(scenario, bundle, 2, seed=100004, backend="jsbsim")
    assert first == again
    assert all(r["success@10"] for r in first), first


def test_upset_ends_the_episode_with_its_own_cause():
    from harness.policies.actors import load_policy
    from harness.rollout.runner import run_episodes

    scenario = load_scenario({"level": 0, "jsbsim": {"upset": {"bank_deg": 5.0}}})
    records = run_episodes(scenario, load_policy("scripted", scenario), 2, seed=100000, backend="jsbsim")
    assert [r["failure_cause"] for r in records] == ["upset", "upset"]


def test_make_env_runs_on_jsbsim():
    from harness import make_env

    env = make_env("level0", backend="jsbsim", seed=3)
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        obs, rewards, terminations, truncations, _ = env.step({a: env.action_space(a).sample() * 0 for a in env.agents})
    assert env.world.backend.name == "jsbsim"
    # Flying straight at 20 m/s: 5 steps of 0.5 s move each UAV 50 m along its heading (within the
    # speed hold's error), and the observation says where it is.
    start = env.world.sampler.draw([np.random.default_rng(3)])
    moved = np.hypot(*(env.world.uav_pos[0] - start.uav_pos[0]).T)
    np.testing.assert_allclose(moved, 50.0, atol=2.0)
    np.testing.assert_allclose(obs["uav_0"][:2], env.world.uav_pos[0, 0] / 1000.0, atol=1e-6)


def test_rate_that_does_not_divide_the_step_is_refused():
    from harness.world.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="jsbsim.rate_hz"):
        load_scenario({"level": 0, "jsbsim": {"rate_hz": 75}})


def test_bench_and_design_cli(tmp_path):
    from typer.testing import CliRunner

    from harness.cli import app

    result = CliRunner().invoke(app, ["bench", "jsbsim", "--seconds", "0.2", "--envs", "1", "--json",
                                      "--scenario", "level0"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["ratio_vs_bare_run"] == pytest.approx(report["aircraft_steps_per_s"] / report["bare_run_steps_per_s"])
    assert report["aircraft_steps"] == report["decision_steps"] * 3 * 30  # 3 aircraft, 30 frames a step at 60 Hz
    assert report["episodes"] >= 4
    bad = CliRunner().invoke(app, ["autopilot", "design", "--speeds", "20"])
    assert bad.exit_code == 2 and "--speeds" in bad.output


def test_wind_and_turbulence_are_applied_after_trim_and_stay_deterministic():
    from harness.dynamics.jsbsim_fleet import FlyingAircraft
    from harness.world.geodetic import ArenaFrame

    settings = JSBSimSettings(wind={"east_mps": 6.0, "turbulence": "milspec", "turbulence_severity": 3})
    runs = []
    for _ in range(2):
        craft = FlyingAircraft(settings, ArenaFrame(40.0, -105.0, 300.0))
        craft.start(0.0, 0.0, 90.0, 25.0, seed=7)  # heading north, wind from the west
        craft.command(0.0, 0.0, 5.0)
        craft.advance(300)
        runs.append({**craft.read(), "psi_deg": craft.fdm["attitude/psi-deg"]})
    state = runs[0]
    assert state == runs[1]
    # The autopilot holds the ground track's lateral acceleration at the commanded zero: the track
    # stays north and the aircraft crabs into the wind by about asin(6 / 25) = 14 deg (west of north).
    assert state["vx"] == pytest.approx(0.0, abs=1.0) and state["vy"] > 20.0
    assert (state["psi_deg"] - 360.0) == pytest.approx(-13.9, abs=4.0)
    assert abs(state["airspeed"] - 25.0) < 2.0 and abs(state["altitude"] - 300.0) < 10.0


def test_every_shipped_scenario_runs_on_jsbsim():
    from harness.policies.actors import load_policy
    from harness.rollout.runner import run_episodes
    from harness.world.scenario import shipped_scenarios

    for path in shipped_scenarios():
        scenario = load_scenario(path)
        record = run_episodes(scenario, load_policy("scripted", scenario), 1, backend="jsbsim")[0]
        assert record["steps"] >= 1, path.name
        # An episode ends by success, a named failure, or its step limit; never in an upset here.
        assert record["end_cause"] in ("success", "obstacle", "wall", "teammate", "target", "timeout"), path.name
        if record["end_cause"] == "timeout":
            assert record["steps"] == resolve_params(scenario).max_steps, path.name


def test_turbulent_episodes_do_not_depend_on_the_batch():
    from harness.policies.actors import load_policy
    from harness.rollout.runner import run_episodes

    scenario = load_scenario({"level": 0, "jsbsim": {"wind": {"turbulence": "milspec", "turbulence_severity": 4}}})
    bundle = load_policy("scripted", scenario)
    one_by_one = run_episodes(scenario, bundle, 2, seed=5, backend="jsbsim", batch=1)
    together = run_episodes(scenario, bundle, 2, seed=5, backend="jsbsim", batch=2)
    assert one_by_one == together


def _fly_commands(craft, seed, commands, x=10.0, y=-20.0, heading=30.0, speed=18.0):
    craft.start(x, y, heading, speed, seed=seed)
    states = [craft.read()]
    for ax, ay in commands:
        craft.command(ax, ay, 0.5)
        craft.advance(30)
        states.append(craft.read())
    return states


@pytest.mark.parametrize("turbulence", ["none", "milspec"])
def test_a_reused_aircraft_flies_as_a_fresh_one(turbulence):
    """An aircraft's FDM is loaded once and reset for each later flight (its property values put back
    as loaded; with turbulence, loaded afresh): a flight is bitwise the same whatever flew before,
    limits saturated (bank, throttle) included, so an episode does not depend on its batch slot."""
    from harness.dynamics.jsbsim_fleet import FlyingAircraft
    from harness.world.geodetic import ArenaFrame

    settings = JSBSimSettings(wind={"east_mps": 3.0, "turbulence": turbulence})
    frame = ArenaFrame(40.0, -105.0, 300.0)
    rng = np.random.default_rng(0)
    flight = [(float(a), float(b)) for a, b in rng.uniform(-1, 1, (24, 2)) * [2.0, 9.0]]
    other = [(float(a), float(b)) for a, b in rng.uniform(-1, 1, (24, 2)) * [3.0, 12.0]]
    fresh = _fly_commands(FlyingAircraft(settings, frame), 5, flight)
    reused = FlyingAircraft(settings, frame)
    before = _fly_commands(reused, 9, other, x=300.0, y=200.0, heading=200.0, speed=22.0)
    assert any(state["saturated"] for state in before)  # the flight before left limits and integrators busy
    assert _fly_commands(reused, 5, flight) == fresh


@pytest.mark.parametrize("heading", [0.0, 30.0, 200.0])
def test_the_cached_level_trim_is_placed_trimmed_where_asked(heading):
    """One level trim per speed and altitude (computed at home, heading north) placed by an
    initialization file: the aircraft starts at the asked position, altitude and heading, in level
    flight at the trim speed, and stays there through the pre-roll."""
    from harness.airframe.model import FT, initial_conditions_xml, level_trim, load_aircraft
    from harness.dynamics.jsbsim_fleet import initial_conditions_file
    from harness.world.geodetic import compass_heading_deg

    trimmed = level_trim("aerosonde-uav", 18.0, 300.0, 40.0, -105.0, 1.0 / 60.0)
    fdm = load_aircraft(dt=1.0 / 60.0)
    fdm.load_ic(initial_conditions_file().write(initial_conditions_xml(trimmed, 40.003, -105.002, 300.0,
                                                                      compass_heading_deg(heading))), False)
    for name, value in trimmed.controls:
        fdm[name] = value
    fdm.run_ic()
    assert fdm["position/lat-geod-deg"] == pytest.approx(40.003, abs=1e-9)
    assert fdm["position/long-gc-deg"] == pytest.approx(-105.002, abs=1e-9)
    assert fdm["position/h-sl-ft"] * FT == pytest.approx(300.0, abs=1e-6)
    assert fdm["attitude/psi-deg"] == pytest.approx(compass_heading_deg(heading), abs=1e-9)
    assert fdm["velocities/vt-fps"] * FT == pytest.approx(18.0, abs=1e-9)
    for name in ("accelerations/udot-ft_sec2", "accelerations/vdot-ft_sec2", "accelerations/wdot-ft_sec2"):
        assert abs(fdm[name]) < 0.05, name  # trimmed: within JSBSim's trim tolerance
    for _ in range(60):
        fdm.run()
    assert abs(fdm["position/h-sl-ft"] * FT - 300.0) < 0.01
    assert abs(fdm["attitude/phi-deg"]) < 0.5 and abs(fdm["velocities/vt-fps"] * FT - 18.0) < 0.01


def test_saturation_flags_follow_the_autopilot_limits():
    from harness.dynamics.jsbsim_fleet import saturation_flags

    assert saturation_flags(0.1, 0.2, 0.3, 0.5, 0.1, 50.0, 30.0, 5.0) == []
    assert saturation_flags(0.9, 1.0, -1.0, 1.0, -1.0, 50.0, 30.0, -31.0) == [
        "bank", "aileron", "rudder", "throttle", "elevator", "pitch"]
    assert saturation_flags(0.0, 0.0, 0.0, 0.0, 0.0, 50.0, 30.0, 0.0) == ["throttle"]  # idle is its lower limit


def test_ground_track_ay_is_the_horizontal_acceleration_across_the_ground_track():
    """The a_y measured from body axes (d . (v x a) / V_g) equals (v_N a_E - v_E a_N) / V_g with the
    specific force rotated to north and east, in a turning, climbing, sideslipping JSBSim flight."""
    from harness.airframe.model import G, measured_ay
    from harness.dynamics.jsbsim_fleet import FlyingAircraft
    from harness.world.geodetic import ArenaFrame

    craft = FlyingAircraft(JSBSimSettings(wind={"east_mps": 4.0}), ArenaFrame(40.0, -105.0, 300.0))
    craft.start(0.0, 0.0, 30.0, 22.0)
    craft.command(1.0, 6.0, 2.0)
    fdm, checked = craft.fdm, 0
    for _ in range(90):
        fdm.run()
        phi, theta, psi = fdm["attitude/phi-rad"], fdm["attitude/theta-rad"], fdm["attitude/psi-rad"]
        cf, sf, ct, st, cp, sp = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
        body_to_ned = np.array([[ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
                                [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
                                [-st, sf * ct, cf * ct]])
        a_north, a_east, _ = G * body_to_ned @ [fdm["accelerations/Nx"], fdm["accelerations/Ny"], -fdm["accelerations/Nz"]]
        v_north, v_east = fdm["velocities/v-north-fps"], fdm["velocities/v-east-fps"]
        expected = (v_north * a_east - v_east * a_north) / fdm["velocities/vg-fps"]
        assert measured_ay(fdm) == pytest.approx(expected, rel=1e-9, abs=1e-9)
        checked += abs(expected) > 1.0
    assert checked > 30  # the turn was flown
