"""The project's JSBSim airframe trims over the envelope the paper needs."""

import math

import pytest

from harness.airframe.model import G, load_aircraft, trim, trim_grid
from harness.paths import data_dir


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
    from harness.airframe.model import dynamic_modes, linearise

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


def _probe_aircraft(root):
    """A copy of the airframe with a probe system: a pid integrating 1 and a 50 ms lag filter on 1."""
    import shutil

    source = data_dir("aircraft") / "aerosonde-uav"
    shutil.copytree(source, root / "aerosonde-uav")
    xml = root / "aerosonde-uav" / "aerosonde-uav.xml"
    xml.write_text(xml.read_text().replace('<system file="autopilot"/>',
                                           '<system file="autopilot"/>\n  <system file="probe"/>'))
    (root / "aerosonde-uav" / "Systems" / "probe.xml").write_text(
        '<?xml version="1.0"?>\n<system name="probe">\n  <property value="1"> probe/one </property>\n'
        '  <channel name="probe">\n'
        '    <pid name="probe/integral"> <input> probe/one </input> <kp> 0 </kp> <ki> 1 </ki> <kd> 0 </kd> </pid>\n'
        '    <lag_filter name="probe/lag"> <input> probe/one </input> <c1> 20.0 </c1> </lag_filter>\n'
        '  </channel>\n</system>\n')
    return root


def test_control_laws_run_at_the_rate_the_model_flies(tmp_path):
    """FCS components take their time step when built: at every allowed jsbsim.rate_hz an integrator
    of 1 reads the simulated time and a 50 ms lag filter its analytic response."""
    from harness.world.scenario import frames_per_step

    root = _probe_aircraft(tmp_path)
    rates = [rate for rate in range(60, 121) if rate * 0.5 == int(rate * 0.5)]
    assert len(rates) == 31
    for rate in rates:
        frames_per_step(rate, 0.5)  # an allowed rate
        fdm = load_aircraft("aerosonde-uav", dt=1.0 / rate, root=root)
        fdm["ic/h-sl-ft"], fdm["ic/vt-fps"] = 1000.0, 70.0
        fdm.run_ic()
        start = fdm["simulation/sim-time-sec"]
        while fdm["simulation/sim-time-sec"] - start < 0.3 - 1e-9:
            fdm.run()
        elapsed = fdm["simulation/sim-time-sec"] - start
        # the integrator starts a few frames early (run_ic runs the FCS once; Adams-Bashforth start)
        assert abs(fdm["probe/integral"] - elapsed) <= 3.0 / rate, rate
        assert fdm["probe/lag"] == pytest.approx(1.0 - math.exp(-20.0 * elapsed), abs=0.003), rate
