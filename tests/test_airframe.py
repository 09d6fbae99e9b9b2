"""The project's JSBSim airframe trims over the envelope the paper needs."""

import math

import pytest

from harness.airframe import G, load_aircraft, trim, trim_grid


def test_loads_quietly_and_is_the_published_size():
    fdm = load_aircraft("aerosonde-uav")
    assert fdm["metrics/Sw-sqft"] == pytest.approx(0.55 / 0.3048**2, rel=1e-4)
    assert fdm["inertia/weight-lbs"] == pytest.approx(11.0 * 2.20462, rel=1e-3)


@pytest.mark.parametrize("speed", [18.0, 20.0, 24.0, 28.0, 32.0, 35.0])
def test_level_trim_from_18_to_35(speed):
    point = trim(load_aircraft(), speed)
    assert point.load_factor == pytest.approx(1.0, abs=0.02)
    assert 0.0 < point.throttle < 1.0 and abs(point.elevator) < 1.0
    assert point.stall_margin_deg > 0.0


def test_steady_turns_up_to_46_deg_across_20_to_32():
    points = trim_grid("aerosonde-uav", [20.0, 24.0, 28.0, 32.0], [15.0, 30.0, 46.0])
    for p in points:
        assert p.trimmed, (p.speed, p.bank_deg)
        assert p.load_factor == pytest.approx(1.0 / math.cos(math.radians(p.bank_deg)), abs=0.03)
        assert p.stall_margin_deg > 0.0
    # The paper's tightest turn, 10 m/s^2 at 20 m/s (bank atan(10 / g) = 45.56 deg), trims with
    # stall margin to spare.
    (paper,) = trim_grid("aerosonde-uav", [20.0], [math.degrees(math.atan(10.0 / G))])
    assert paper.trimmed and paper.stall_margin_deg > 1.0
    assert paper.load_factor == pytest.approx(math.hypot(1.0, 10.0 / G), abs=0.03)  # body-axis Nz


def test_beyond_the_envelope_trim_fails():
    (p,) = trim_grid("aerosonde-uav", [18.0], [60.0])
    assert not p.trimmed


def test_envelope_cli_prints_clean_json():
    import json

    from typer.testing import CliRunner

    from harness.cli import app

    result = CliRunner().invoke(app, ["airframe", "envelope", "--speeds", "20,32", "--json"])
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout)
    assert [r["speed"] for r in rows] == [20.0, 32.0]
    assert rows[0]["max_bank_deg"] >= 46.0 and rows[0]["radius_min"] <= 40.0 * 1.01


@pytest.mark.parametrize("speed", [20.0, 32.0])
def test_linearised_modes_are_those_of_a_conventional_aircraft(speed):
    from harness.airframe import dynamic_modes, linearise

    fdm = load_aircraft()
    trim(fdm, speed)
    lin = linearise(fdm)
    assert lin.A.shape == (12, 12) and lin.B.shape == (12, 4)
    assert lin.u_names == ["ThtlCmd", "DaCmd", "DeCmd", "DrCmd"]
    modes = dynamic_modes(lin)
    assert set(modes) == {"short_period", "dutch_roll", "phugoid", "roll", "spiral"}
    assert modes["short_period"].real < -2.0 and modes["dutch_roll"].real < -0.5
    assert modes["roll"].real < -10.0 and -0.2 < modes["phugoid"].real < 0.0
    assert modes["spiral"].real < 0.15  # mildly unstable at most: time to double > 4.6 s
