"""Loop designs from JSBSim's linearisation meet the margins at every grid speed."""

import pytest

from harness.airframe.design import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG, actuator, design_roll
from harness.airframe.model import linearise, load_aircraft, trim


@pytest.mark.parametrize("speed", [20.0, 24.0, 28.0, 32.0])
def test_roll_loop_margins_and_response(speed):
    fdm = load_aircraft()
    trim(fdm, speed)
    design = design_roll(linearise(fdm), speed)
    assert design.gain_margin_db >= MIN_GAIN_MARGIN_DB
    assert design.phase_margin_deg >= MIN_PHASE_MARGIN_DEG
    assert 0.05 < design.rise_time_s < 1.0 and design.overshoot_pct < 15.0
    assert design.gains["kp"] > 0.0 and design.gains["kd"] >= 0.0


def test_roll_gain_is_scheduled_down_with_dynamic_pressure():
    gains = []
    for speed in (20.0, 32.0):
        fdm = load_aircraft()
        trim(fdm, speed)
        gains.append(design_roll(linearise(fdm), speed).gains["kp"])
    assert gains[1] < gains[0] * 0.6  # aileron authority grows ~ V^2: (20/32)^2 = 0.39


def test_actuator_model_lags_and_delays():
    import numpy as np

    response = actuator()(1j * 20.0)  # at the servo's corner frequency 1/tau
    assert abs(response) == pytest.approx(1 / np.sqrt(2), rel=1e-6)
    assert np.angle(response, deg=True) < -45.0  # lag plus the sample delay's phase


@pytest.mark.slow
@pytest.mark.parametrize("speed", [20.0, 32.0])
def test_sideslip_loop_margins_with_roll_loop_closed(speed):
    from harness.airframe.design import design_sideslip

    fdm = load_aircraft()
    trim(fdm, speed)
    lin = linearise(fdm)
    design = design_sideslip(lin, speed, design_roll(lin, speed))
    assert design.gain_margin_db >= MIN_GAIN_MARGIN_DB
    assert design.phase_margin_deg >= MIN_PHASE_MARGIN_DEG
    assert design.gains["k_int"] > 0.0 and design.gains["k_beta"] > 0.0
    assert design.overshoot_pct < 10.0 and design.rise_time_s < 5.0


def _shipped_design() -> dict:
    import json

    from harness.paths import data_dir

    return json.loads((data_dir("aircraft") / "aerosonde-uav" / "design" / "design.json").read_text())


def test_design_json_holds_the_design_as_flown():
    """design.json carries, beside each prediction, the same step flown in JSBSim, and the a_y
    figures of merit at every design speed (the closing numbers of `harness autopilot design`)."""
    flown = _shipped_design()["flown"]
    assert flown["rate_hz"] == 60
    assert {(c["loop"], c["speed"]) for c in flown["checks"]} == {
        (loop, speed) for loop in ("lateral_accel", "speed", "altitude") for speed in (20.0, 32.0)}
    for check in flown["checks"]:
        for side in ("predicted", "flown"):
            assert 0.0 < check[side]["rise_time_s"] < 10.0 and check[side]["overshoot_pct"] >= 0.0, check
    assert [row["speed"] for row in flown["lateral"]] == [20.0, 24.0, 28.0, 32.0]
    for row in flown["lateral"]:
        # The autopilot can reverse no faster than the airframe rolls with full aileron.
        assert row["reversal"]["equivalent_lag_s"] >= row["reversal_bound"]["equivalent_lag_s"] - 0.02, row
        assert row["step"]["max_sideslip_deg"] > 0.0


def test_the_autopilot_as_flown_is_the_autopilot_as_designed():
    """Every loop with a command of its own, at the lowest and highest design speeds: the small step
    flown in JSBSim has the rise time (within 25 %) and overshoot (within 10 points) the linear design
    predicts (`harness autopilot design` exits 1 otherwise)."""
    flown = _shipped_design()["flown"]
    assert flown["all_agree"] is True
    assert all(check["agrees"] for check in flown["checks"]), [
        (c["loop"], c["speed"]) for c in flown["checks"] if not c["agrees"]]


@pytest.mark.slow
def test_the_flown_figures_in_design_json_are_reproduced_by_flying_the_shipped_gains():
    from harness.airframe.flight_tests import lateral_figures
    from harness.world.scenario import JSBSimSettings

    stored = _shipped_design()["flown"]["lateral"]
    fresh = lateral_figures(JSBSimSettings(), [row["speed"] for row in stored])
    assert fresh == stored  # bitwise: JSBSim runs are deterministic


def test_the_design_models_the_a_y_integral_at_the_rate_the_autopilot_runs_it():
    """The a_y integral's channel in Systems/autopilot.xml runs every AY_INTEGRAL_FRAMES frames, the
    rate whose hold the lateral-acceleration design puts in its loop."""
    import xml.etree.ElementTree as ET

    from harness.airframe.design import AY_INTEGRAL_FRAMES
    from harness.paths import data_dir

    root = ET.parse(data_dir("aircraft") / "aerosonde-uav" / "Systems" / "autopilot.xml").getroot()
    [channel] = [c for c in root.iter("channel") if any(p.get("name") == "ap/ay-integral" for p in c.iter("pid"))]
    assert int(channel.get("execrate", "1")) == AY_INTEGRAL_FRAMES
    assert _shipped_design()["method"]["ay_integral_hold_delay_s"] == pytest.approx(AY_INTEGRAL_FRAMES / 60.0 / 2.0)


def test_every_loop_of_the_shipped_design_meets_the_margins():
    """The margins as designed, read from design.json at every design speed (designing them again
    takes ~9 s a speed: tests/test_jsbsim_backend.py, marked slow)."""
    from harness.airframe.design import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG

    design = _shipped_design()
    loops = {(row["loop"], row["speed"]) for row in design["loops"]}
    assert loops == {(loop, speed) for loop in ("roll", "sideslip", "lateral_accel", "speed", "altitude")
                     for speed in (20.0, 24.0, 28.0, 32.0)}
    for row in design["loops"]:
        assert row["gain_margin_db"] >= MIN_GAIN_MARGIN_DB and row["phase_margin_deg"] >= MIN_PHASE_MARGIN_DEG, row
    assert design["all_margins_met"] is True
