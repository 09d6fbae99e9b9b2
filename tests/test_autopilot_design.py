"""Loop designs from JSBSim's linearisation meet the margins at every grid speed."""

import pytest

from harness.airframe import linearise, load_aircraft, trim
from harness.autopilot.design import MIN_GAIN_MARGIN_DB, MIN_PHASE_MARGIN_DEG, actuator, design_roll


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
    from harness.autopilot.design import design_sideslip

    fdm = load_aircraft()
    trim(fdm, speed)
    lin = linearise(fdm)
    design = design_sideslip(lin, speed, design_roll(lin, speed))
    assert design.gain_margin_db >= MIN_GAIN_MARGIN_DB
    assert design.phase_margin_deg >= MIN_PHASE_MARGIN_DEG
    assert design.gains["k_int"] > 0.0 and design.gains["k_beta"] > 0.0
    assert design.overshoot_pct < 10.0 and design.rise_time_s < 5.0
