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
    """The rate gain falls as the aileron's authority a2 grows (~V^2): the loop's crossover is set by
    kd a2, and the law's zero kp / kd sits at the same multiple of the roll-stopping lag."""
    from harness.airframe.design import roll_mode

    designs = []
    for speed in (20.0, 32.0):
        fdm = load_aircraft()
        trim(fdm, speed)
        lin = linearise(fdm)
        designs.append((design_roll(lin, speed), roll_mode(lin)[1]))
    (slow, a2_slow), (fast, a2_fast) = designs
    assert fast.gains["kd"] < 0.7 * slow.gains["kd"]
    assert 0.5 < (fast.gains["kd"] * a2_fast) / (slow.gains["kd"] * a2_slow) < 2.0
    assert fast.gains["zero_multiple"] == slow.gains["zero_multiple"]


def test_fast_frequency_response_equals_python_controls():
    import control
    import numpy as np

    from harness.airframe.design import siso_frequency_response

    system = control.ss(control.tf([1.0, 3.0], [1.0, 2.0, 10.0])) * actuator()
    w = np.logspace(-2, 3, 500)
    assert np.allclose(siso_frequency_response(system, w), np.squeeze(control.frequency_response(system, w).complex),
                       rtol=1e-12, atol=1e-14)


def test_the_two_degree_tracking_system_is_minimal_and_has_unit_dc_gain():
    """u = r / g + C (M r - y) through an integrating C: one integrator, DC gain 1, and the response
    of the formula G (1/g + C M) / (1 + G C) at every frequency."""
    import control
    import numpy as np

    from harness.airframe.design import two_degree_tracking

    plant = control.ss(control.tf([9.0], [0.05, 1.0])) * control.ss(control.tf([1.0], [0.2, 1.0]))
    integral = control.ss([[0.0]], [[1.0]], [[0.3]], [[0.0]])
    reference = control.ss(control.tf([1.0], [0.25, 1.0]))
    tracking = two_degree_tracking(plant, integral, reference, 1.0 / 9.80665)
    assert tracking.nstates == plant.nstates + 1 + reference.nstates
    assert float(np.squeeze(control.dcgain(tracking))) == pytest.approx(1.0, abs=1e-12)
    for w in (0.3, 2.0, 15.0):
        s = 1j * w
        g, c, m = (complex(np.squeeze(x(s))) for x in (plant, integral, reference))
        assert complex(np.squeeze(tracking(s))) == pytest.approx(g * (1 / 9.80665 + c * m) / (1 + g * c), rel=1e-9)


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
    from harness.airframe.design import aileron_margins, sideslip_response

    roll = design_roll(lin, speed)
    design = design_sideslip(lin, speed, roll)
    assert design.gain_margin_db >= MIN_GAIN_MARGIN_DB
    assert design.phase_margin_deg >= MIN_PHASE_MARGIN_DEG
    assert design.gains["k_int"] > 0.0 and design.gains["k_beta"] > 0.0
    assert design.overshoot_pct < 10.0 and design.rise_time_s < 5.0
    # The interconnect: kept where it leaves the roll law its margins too, and it takes the slip out of
    # a full-aileron roll on the linear model.
    gm_db, pm = aileron_margins(lin, speed, roll, design.gains)
    assert gm_db >= MIN_GAIN_MARGIN_DB and pm >= MIN_PHASE_MARGIN_DEG
    assert design.gains["k_da"] > 0.0
    assert sideslip_response(lin, speed, roll.gains, design.gains) < 0.5 * sideslip_response(
        lin, speed, roll.gains, {**design.gains, "k_da": 0.0})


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
        # The shipped design at the airframe's limit (issue 39): the 0 -> 10 m/s^2 step and the
        # +10 -> -10 reversal within 1.15x of the time-optimal coordinated roll's T_eq, the sideslip
        # within 5 deg (a check on the shipped data; flying the gains again reproduces it bitwise:
        # test_the_flown_figures_in_design_json_are_reproduced_by_flying_the_shipped_gains, slow).
        for name in ("step", "reversal"):
            assert row[f"{name}_ratio"] <= 1.15, row
            assert 0.0 < row[name]["max_sideslip_deg"] <= 5.0, row
    assert [r["speed"] for r in flown["roll_authority"]] == [20.0, 24.0, 28.0, 32.0]
    for check in flown["checks"]:  # a-priori predictions, the flight's own excursion only as a diagnosis
        if check["loop"] in ("speed", "altitude"):
            assert check["predicted_alpha_excursion_deg"] > 0.0 and set(check["corrected"]) == set(check["predicted"])


def test_the_roll_authority_in_airframe_json_is_the_designs_flown_one():
    from harness.airframe.facts import read_facts

    assert read_facts("aerosonde-uav")["roll_authority"] == _shipped_design()["flown"]["roll_authority"]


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
