"""Any JSBSim airframe: named by path, prepared into a flyable folder, measured, checked against the
scenario's envelope before flying (docs/aircraft.md)."""

from __future__ import annotations

import hashlib
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from harness.cli import app

jsbsim = pytest.importorskip("jsbsim")
STOCK = Path(jsbsim.get_default_root_dir()) / "aircraft"


def tree_hash(folder: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(folder)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def shipped_copy(tmp_path: Path, name: str = "plane") -> Path:
    from harness.paths import data_dir

    folder = tmp_path / name
    shutil.copytree(data_dir("aircraft") / "aerosonde-uav", folder)
    (folder / "aerosonde-uav.xml").rename(folder / f"{name}.xml")
    return folder


def test_an_aircraft_is_a_shipped_name_or_a_path(tmp_path, monkeypatch):
    from harness.airframe.folder import AircraftError, aircraft_folder, is_path
    from harness.paths import data_dir

    assert aircraft_folder("aerosonde-uav") == (data_dir("aircraft") / "aerosonde-uav").resolve()
    plane = shipped_copy(tmp_path)
    assert aircraft_folder(str(plane)) == plane.resolve()
    monkeypatch.chdir(tmp_path)
    assert aircraft_folder("./plane") == plane.resolve()
    assert not is_path("plane") and is_path("./plane") and is_path("a/b") and is_path("~/x")
    for reference, needle in (("plane", "no shipped airframe"), ("./missing", "no such folder"),
                              (str(tmp_path), "no " + tmp_path.name + ".xml")):
        with pytest.raises(AircraftError, match=needle) as error:
            aircraft_folder(reference)
        assert "\n" not in str(error.value)


def test_a_scenario_names_its_airframe_by_a_path_relative_to_the_file(tmp_path, monkeypatch):
    from harness.world.scenario import ScenarioError, load_scenario

    plane = shipped_copy(tmp_path / "airframes")
    (tmp_path / "scenarios").mkdir()
    path = tmp_path / "scenarios" / "mine.yaml"
    path.write_text("level: 1\njsbsim:\n  aircraft: ../airframes/plane\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert load_scenario(path).jsbsim.aircraft == str(plane.resolve())
    path.write_text("level: 1\njsbsim:\n  aircraft: ../airframes/nothing\n")
    with pytest.raises(ScenarioError, match=r"jsbsim\.aircraft: .*no such folder"):
        load_scenario(path)


def test_evaluate_flies_an_airframe_given_by_path_and_the_record_has_a_finite_stall_margin(tmp_path):
    import pyarrow.parquet as pq

    plane = shipped_copy(tmp_path)
    before = tree_hash(plane)
    result = CliRunner().invoke(app, ["evaluate", "level0", "--policy", "scripted", "--backend", "jsbsim",
                                      "--episodes", "1", "--aircraft", str(plane), "--record",
                                      "--out", str(tmp_path / "run"), "--workers", "1"])
    assert result.exit_code == 0, result.output
    margins = pq.read_table(tmp_path / "run" / "steps.parquet", columns=["stall_margin_deg", "vehicle"])
    values = [m for m, v in zip(margins["stall_margin_deg"].to_pylist(), margins["vehicle"].to_pylist())
              if v != "target" and m is not None]
    assert values and all(math.isfinite(m) and m > 0 for m in values)
    assert tree_hash(plane) == before  # read, never written


def test_the_stall_angle_is_measured_from_the_airframes_lift():
    from harness.airframe.facts import read_facts
    from harness.airframe.measure import measure_stall

    measured = measure_stall("aerosonde-uav", 28.0)
    assert measured["alpha_deg"] == pytest.approx(12.0, abs=0.25)  # the lift table's peak (SOURCES.md)
    assert read_facts("aerosonde-uav")["stall"]["alpha_deg"] == pytest.approx(measured["alpha_deg"])
    stock = measure_stall(STOCK / "c172p", 40.0)
    assert 12.0 < stock["alpha_deg"] < 20.0 and stock["cl_max"] > 1.0


@pytest.mark.parametrize("name, kind", [("J3Cub", "piston"), ("pc7", "turboprop"), ("Pterosaur", "electric")])
def test_engines_of_each_kind_run_after_loading(tmp_path, name, kind):
    """A stock airframe's engines are started as JSBSim starts them in flight, and make thrust."""
    from harness.airframe.model import FT, load_aircraft
    from harness.airframe.prepare import attach_defaults, stage_folder

    staged = stage_folder(STOCK / name, tmp_path / name, name, log=lambda _: None)
    assert staged["kinds"] == [kind] * len(staged["kinds"]) and staged["kinds"]
    attach_defaults(tmp_path / name, name, 30.0)  # Pterosaur reads /controls/flight/wing-fold
    fdm = load_aircraft(tmp_path / name)
    fdm["ic/h-sl-ft"] = 1000.0 / FT
    fdm["ic/vt-fps"] = 30.0 / FT
    fdm.run_ic()
    for index in range(fdm.get_propulsion().get_num_engines()):
        if kind != "electric":  # JSBSim's electric motor has no running state: it turns when powered
            assert fdm[f"propulsion/engine[{index}]/set-running"] == 1
        fdm[f"fcs/throttle-cmd-norm[{index}]"] = 1.0
    for _ in range(480):  # 4 s at 120 Hz: a turboprop spools up in about 2
        fdm.run()
    if name == "Pterosaur":  # the one electric engine JSBSim ships ("dummy") declares 0 W
        assert fdm["forces/fbx-prop-lbs"] == 0.0
    else:
        assert fdm["forces/fbx-prop-lbs"] > 1.0


def test_the_shipped_electric_motor_makes_thrust_without_a_start():
    from harness.airframe.model import FT, load_aircraft

    fdm = load_aircraft("aerosonde-uav")
    fdm["ic/h-sl-ft"] = 300.0 / FT
    fdm["ic/vt-fps"] = 24.0 / FT
    fdm.run_ic()
    fdm["fcs/throttle-cmd-norm"] = 1.0
    for _ in range(60):
        fdm.run()
    assert fdm["forces/fbx-prop-lbs"] > 1.0


def test_stage_attaches_the_autopilot_without_touching_the_source(tmp_path):
    from harness.airframe.measure import measure_stall
    from harness.airframe.model import load_aircraft, trim
    from harness.airframe.prepare import attach_defaults, stage_folder

    source = STOCK / "J3Cub"
    before = tree_hash(source)
    stage = tmp_path / "cub"
    staged = stage_folder(source, stage, "cub", log=lambda _: None)
    attach_defaults(stage, "cub", 24.0)
    assert staged["bridge"] and staged["attached_systems"] == ["autopilot-gains", "autopilot", "harness-bridge"]
    assert (stage / "cub.xml").is_file() and (stage / "Engines" / "Continental A-65-8.xml").is_file()
    text = (stage / "cub.xml").read_text()
    assert text.index('file="harness-bridge"') < text.index('file="Conventional Controls.xml"')
    fdm = load_aircraft(stage)
    assert fdm["ap/engage"] == 0 and fdm.get_property_manager().hasNode("harness/bridge/elevator")
    point = trim(fdm, 24.0, aircraft=stage)  # the bridge leaves the trim path alone
    assert point.trimmed and 0.0 < point.throttle < 1.0
    assert measure_stall(stage, 28.0)["alpha_deg"] == pytest.approx(15.0, abs=0.5)
    assert tree_hash(source) == before


def facts_copy(tmp_path: Path, **changes) -> Path:
    plane = shipped_copy(tmp_path)
    facts = json.loads((plane / "airframe.json").read_text())
    facts.update(changes)
    (plane / "airframe.json").write_text(json.dumps(facts))
    return plane


def test_an_airframe_that_cannot_fly_the_envelope_is_refused_before_flying(tmp_path):
    plane = facts_copy(tmp_path, level_trim_range=[24.0, 40.0])
    out = tmp_path / "run"
    args = ["evaluate", "level0", "--policy", "scripted", "--backend", "jsbsim", "--episodes", "1",
            "--aircraft", str(plane), "--out", str(out), "--workers", "1"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and not out.exists()
    assert result.stderr.count("\n") == 1 and "no level trim at V_min 20 m/s" in result.stderr
    assert "--allow-envelope-exceedance" in result.stderr
    check = CliRunner().invoke(app, ["scenario", "check", "level0"])
    assert check.exit_code == 0, check.output
    scenario = tmp_path / "low.yaml"
    scenario.write_text("level: 0\njsbsim:\n  aircraft: ./plane\n")
    check = CliRunner().invoke(app, ["scenario", "check", str(scenario)])
    assert check.exit_code == 2 and "no level trim at V_min 20 m/s" in check.stderr
    check = CliRunner().invoke(app, ["scenario", "check", str(scenario), "--allow-envelope-exceedance"])
    assert check.exit_code == 0 and "envelope exceeded: " in check.stdout
    flown = CliRunner().invoke(app, [*args, "--allow-envelope-exceedance"])
    assert flown.exit_code == 0, flown.output
    summary = json.loads((out / "summary.json").read_text())
    assert "no level trim at V_min 20 m/s" in summary["envelope_exceedances"][0]
    # a_y_max beyond the steady bank the airframe measured
    steep = facts_copy(tmp_path / "b", turns=[{"speed": 24.0, "max_bank_deg": 30.0, "load_factor": 1.15,
                                               "radius_min": 100.0}])
    result = CliRunner().invoke(app, [*args[:-4], "--aircraft", str(steep), "--out", str(tmp_path / "run2")])
    assert result.exit_code == 2 and "needs 45.6 deg of bank; at 24 m/s its steepest steady level turn is 30 deg" \
        in result.stderr


def test_airframe_envelope_of_an_airframe_that_does_not_trim_is_strict_json():
    result = CliRunner().invoke(app, ["airframe", "envelope", "--aircraft", str(STOCK / "c172p"), "--speeds",
                                      "20,28", "--json"])  # it trims from 26 m/s
    assert result.exit_code == 0, result.output
    rows = json.loads(result.stdout, parse_constant=lambda name: pytest.fail(f"{name} in --json"))
    slow, fast = rows
    assert slow["max_bank_deg"] == 0.0 and slow["radius_min"] is None and slow["alpha_deg"] is None
    assert fast["max_bank_deg"] > 0.0 and fast["radius_min"] > 0 and fast["stall_margin_deg"] is None  # no facts
    text = CliRunner().invoke(app, ["airframe", "envelope", "--aircraft", str(STOCK / "c172p"), "--speeds", "20"])
    assert text.exit_code == 0 and "no steady turn trims" in text.output


@pytest.mark.parametrize("command", [["autopilot", "design"], ["calibrate"]])
def test_design_and_calibration_never_write_into_a_folder_named_by_path(tmp_path, command):
    plane = shipped_copy(tmp_path)
    before = tree_hash(plane)
    result = CliRunner().invoke(app, [*command, "--aircraft", str(plane)])
    assert result.exit_code == 2 and result.stderr.count("\n") == 1
    assert "rewrites the shipped airframes' files only" in result.stderr and "aircraft prepare" in result.stderr
    assert tree_hash(plane) == before


def test_prepare_refuses_bad_input_in_one_line_and_writes_nothing(tmp_path):
    plane = shipped_copy(tmp_path)
    before = tree_hash(plane)
    (tmp_path / "taken").mkdir()
    cases = [
        ([str(plane), "--out", str(tmp_path / "taken")], "exists; prepare writes a new folder"),
        ([str(plane), "--out", str(plane / "inside")], "inside the source folder"),
        ([str(plane), "--out", str(tmp_path / "no" / "such" / "dir")], "no folder"),
        ([str(tmp_path / "missing"), "--out", str(tmp_path / "x")], "no such folder"),
        ([str(plane), "--out", str(tmp_path / "y"), "--speeds", "30,20"], "--speeds"),
        ([str(STOCK / "c172p"), "--out", str(tmp_path / "z"), "--speeds", "20,32"], "no level trim at 20 m/s of the design speeds (it trims from 26 to 48 m/s)"),
    ]
    for args, needle in cases:
        result = CliRunner().invoke(app, ["aircraft", "prepare", *args])
        assert result.exit_code == 2, (args, result.output)
        assert result.stderr.count("\n") == 1 and needle in result.stderr, (needle, result.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plane", "taken"]  # no staging folder left behind
    assert tree_hash(plane) == before


@pytest.mark.slow
def test_prepare_a_stock_airframe_end_to_end(tmp_path):
    """`aircraft prepare` on the JSBSim package's J3Cub: a flyable folder with everything docs/aircraft.md
    lists, the source unchanged, and the checks' verdict in the exit code (about 4 minutes)."""
    source = STOCK / "J3Cub"
    before = tree_hash(source)
    out = tmp_path / "cub"
    result = CliRunner().invoke(app, ["aircraft", "prepare", str(source), "--out", str(out), "--json"])
    assert result.exit_code in (0, 1), result.output
    summary = json.loads(result.stdout)
    assert (result.exit_code == 0) == (not summary["disagreements"])
    facts = json.loads((out / "airframe.json").read_text())
    assert math.isfinite(facts["stall"]["alpha_deg"]) and facts["engine"]["kinds"] == ["piston"]
    assert facts["level_trim_range"][0] <= 20.0 and facts["level_trim_range"][1] >= 32.0
    for name in ("cub.xml", "Systems/autopilot.xml", "Systems/autopilot-gains.xml", "Systems/harness-bridge.xml",
                 "design/design.json", "design/design.md", "design/reduced-order.json"):
        assert (out / name).is_file(), name
    assert all("step_bound" in row and "reversal_bound" in row for row in summary["lateral"])
    assert tree_hash(source) == before


def test_the_feed_forward_tables_follow_the_design_speeds():
    """The tables cover 0.9 x the lowest to 1.1 x the highest design speed, whatever the airframe's
    speed range: the shipped grid for 20..32 m/s, another for a faster airframe."""
    from harness.airframe.design import DESIGN_SPEEDS, FEEDFORWARD_SPEEDS, feedforward_speeds

    assert feedforward_speeds(DESIGN_SPEEDS) == FEEDFORWARD_SPEEDS
    fast = feedforward_speeds((50.0, 55.0, 60.0))
    assert fast[0] == pytest.approx(45.0) and fast[-1] == 66.0 and list(fast) == sorted(fast)


@pytest.mark.parametrize("name, low, high", [("J3Cub", 0.8, 1.6), ("DHC6", 2.0, 4.5)])
def test_the_thrust_lag_is_measured_against_an_unstepped_twin(tmp_path, name, low, high):
    """A piston's propeller takes about a second to follow the throttle, a turboprop several; the
    shipped electric motor follows at once. The DHC6's governor moves its thrust by hundreds of lbf
    after a trim with no step at all: only the stepped-minus-twin difference reads as the lag."""
    from harness.airframe.design import thrust_lag
    from harness.airframe.prepare import attach_defaults, stage_folder

    stage = tmp_path / name.lower()
    stage_folder(STOCK / name, stage, stage.name, log=lambda _: None)
    speed = 24.0 if name == "J3Cub" else 60.0
    attach_defaults(stage, stage.name, speed)
    assert low <= thrust_lag(str(stage), speed) <= high
    if name == "DHC6":  # the governor's own transient, which a measurement without the twin would read
        from harness.airframe.model import load_aircraft, trim

        fdm = load_aircraft(str(stage), dt=1 / 60)
        fdm["ap/engage"] = 0
        trim(fdm, speed, aircraft=str(stage))
        start = fdm["forces/fbx-prop-lbs"]
        moved = 0.0
        for _ in range(8 * 60):
            fdm.run()
            moved = max(moved, abs(fdm["forces/fbx-prop-lbs"] - start))
        assert moved > 100.0
    assert thrust_lag("aerosonde-uav", 24.0) == 0.0


def test_the_airspeed_reference_is_bounded_by_the_airframes_level_trim_range(tmp_path):
    """autopilot.xml's defaults (18-35 m/s) would clamp a faster airframe's speed reference; the
    flight code sets the bounds from airframe.json's measured level-trim range at every start."""
    from harness.dynamics.jsbsim_fleet import FlyingAircraft
    from harness.world.geodetic import ArenaFrame
    from harness.world.scenario import HomePosition, JSBSimSettings

    plane = facts_copy(tmp_path, level_trim_range=[17.0, 41.0])
    craft = FlyingAircraft(JSBSimSettings(aircraft=str(plane)), ArenaFrame.from_home(HomePosition()))
    craft.start(0.0, 0.0, 90.0, 24.0)
    assert (craft.fdm["ap/limit/speed-min-mps"], craft.fdm["ap/limit/speed-max-mps"]) == (17.0, 41.0)
    craft.fdm["ap/speed-cmd-mps"] = 40.0
    craft.fdm.run()
    assert craft.fdm["ap/speed-ref-mps"] == pytest.approx(40.0)
    # A start below the range (a scenario flown with --allow-envelope-exceedance) trims at its low end.
    slow = FlyingAircraft(JSBSimSettings(aircraft=str(facts_copy(tmp_path / "s", level_trim_range=[23.0, 41.0]))),
                          ArenaFrame.from_home(HomePosition()))
    slow.start(0.0, 0.0, 90.0, 20.0)
    assert slow.read()["airspeed"] == pytest.approx(23.0, abs=0.3) and slow.speed_ref == 23.0
    broken = facts_copy(tmp_path / "b", level_trim_range=[30.0])
    with pytest.raises(Exception, match="level_trim_range"):
        FlyingAircraft(JSBSimSettings(aircraft=str(broken)), ArenaFrame.from_home(HomePosition()))


def test_the_speed_loops_feed_forward_slope_is_the_tables_secant_over_the_step():
    """JSBSim interpolates the feed-forward tables linearly: a speed step up from a grid speed moves
    along the segment above it, which near a minimum-power speed is not the central gradient."""
    from harness.airframe.design import SPEED_CHECK_STEP, feedforward_slopes

    speeds = [18.0, 20.0, 22.0, 24.0]
    bowl = [0.60, 0.52, 0.50, 0.51]  # throttle for level flight: a minimum near 22 m/s
    feedforward = {"speeds": speeds, **{key: {"level": bowl} for key in ("throttle", "elevator", "alpha_rad",
                                                                          "theta_rad")}}
    slopes = feedforward_slopes(feedforward, 20.0)
    assert slopes["throttle"] == pytest.approx((0.50 - 0.52) / 2.0)  # the segment 20..22
    assert slopes["throttle"] != pytest.approx((0.50 - 0.60) / 4.0)  # not the central gradient
    between = feedforward_slopes(feedforward, 21.9)  # a step that crosses the breakpoint at 22
    expected = (np.interp(21.9 + SPEED_CHECK_STEP, speeds, bowl) - np.interp(21.9, speeds, bowl)) / SPEED_CHECK_STEP
    assert between["elevator"] == pytest.approx(expected)


def test_the_angle_of_attack_column_is_the_secant_where_the_lift_table_bends(tmp_path):
    """The t6texan2 trims at 60 m/s 0.3 deg above a breakpoint of its CL(alpha) table (dCL/dalpha 10 per
    rad over that segment, 4.5 over the next): over the +-1 deg a 1 m altitude step moves alpha, the
    lift slope the aircraft flies is far lower than JSBSim's tangent. The same measurement over a tiny
    excursion reproduces JSBSim's linearisation, and the shipped airframe, linear there, is left as it is."""
    from harness.airframe.design import ALPHA_SECANT_MIN_CHANGE, alpha_secant
    from harness.airframe.model import linearise, load_aircraft, trim
    from harness.airframe.prepare import attach_defaults, stage_folder

    stage = tmp_path / "t6"
    stage_folder(STOCK / "t6texan2", stage, stage.name, log=lambda _: None)
    attach_defaults(stage, stage.name, 60.0)
    fdm = load_aircraft(str(stage))
    fdm["ap/engage"] = 0
    trim(fdm, 60.0, aircraft=str(stage))
    lin = linearise(fdm)
    alpha = lin.x_names.index("Alpha")
    tiny, tiny_change = alpha_secant(fdm, lin, delta_deg=0.01)
    assert tiny is lin and tiny_change < 1e-4
    secant, change = alpha_secant(fdm, lin)
    assert change > 0.2 and secant is not lin
    assert abs(secant.A[alpha, alpha]) < 0.8 * abs(lin.A[alpha, alpha])  # lift builds more slowly over +-1 deg
    assert np.array_equal(secant.B, lin.B) and np.array_equal(np.delete(secant.A, alpha, axis=1),
                                                               np.delete(lin.A, alpha, axis=1))
    shipped = load_aircraft("aerosonde-uav")
    shipped["ap/engage"] = 0
    trim(shipped, 24.0)
    lin = linearise(shipped)
    same, change = alpha_secant(shipped, lin)
    assert same is lin and change < ALPHA_SECANT_MIN_CHANGE / 100


@pytest.mark.slow
@pytest.mark.parametrize("name, speeds", [("J3Cub", None), ("t6texan2", "50,55,60")])
def test_stock_airframes_of_two_kinds_prepare_with_every_flown_check_agreeing(tmp_path, name, speeds):
    """A piston taildragger (18-46 m/s) and a turbine trainer (47-89 m/s): `aircraft prepare` exits 0,
    every flown check agreeing with its design, and the source is unchanged (2 and 1 minutes)."""
    source = STOCK / name
    before = tree_hash(source)
    args = ["aircraft", "prepare", str(source), "--out", str(tmp_path / name), "--json"]
    result = CliRunner().invoke(app, args + (["--speeds", speeds] if speeds else []))
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert not summary["disagreements"] and summary["checks"] and all(c["agrees"] for c in summary["checks"])
    assert tree_hash(source) == before
