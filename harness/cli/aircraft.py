"""``harness autopilot design``, ``harness calibrate`` and ``harness airframe envelope``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from harness.cli.common import (
    _floats,
    aircraft_app,
    airframe_app,
    app,
    autopilot_app,
    fail,
)


def _shipped_folder(aircraft: str, command: str) -> Path:
    """The shipped airframe folder a design or calibration rewrites; a folder named by path is refused
    (the harness never writes into a folder it was pointed at: ``aircraft prepare`` writes a copy)."""
    from harness.airframe.folder import AircraftError, aircraft_folder, is_shipped

    try:
        folder = aircraft_folder(aircraft)
    except AircraftError as error:
        fail(f"--aircraft: {error}")
    if not is_shipped(folder):
        fail(f"--aircraft {aircraft}: {command} rewrites the shipped airframes' files only; for a folder of your own, "
             f"`harness aircraft prepare {aircraft} --out DIR` writes a prepared copy")
    return folder


@autopilot_app.command("design")
def autopilot_design(
    aircraft: str = typer.Option("aerosonde-uav", "--aircraft", help="A shipped airframe (its folder under aircraft/ "
                                                                     "is rewritten; any other: aircraft prepare)."),
    speeds: str = typer.Option("20,24,28,32", "--speeds", help="Design grid, m/s (at least two)."),
    as_json: bool = typer.Option(False, "--json", help="Print design.json to stdout as well."),
) -> None:
    """Design every autopilot loop from JSBSim's linearisation; write gains, design.json and a report."""
    from harness.airframe.design import design_aircraft
    from harness.airframe.design_report import all_margins_met, design_json, flown_agrees, write_design
    from harness.airframe.facts import FACTS_FILE
    from harness.airframe.flight_tests import fly_design
    from harness.airframe.model import AircraftError, TrimError
    from harness.atomic import null_if_not_finite, write_json

    grid = _floats(speeds, "--speeds", 5.0, 100.0)
    if len(grid) < 2 or sorted(grid) != grid or len(set(grid)) != len(grid):
        fail("--speeds: give at least two increasing airspeeds")
    folder = _shipped_folder(aircraft, "autopilot design")
    try:
        design = design_aircraft(aircraft, grid)
    except (AircraftError, TrimError) as error:
        fail(f"--aircraft {aircraft}: {error}")
    command = f"harness autopilot design --aircraft {aircraft} --speeds {','.join(f'{v:g}' for v in grid)}"
    design["flown"] = fly_design(design, command)  # the gains as JSBSim flies them, beside the prediction
    written = write_design(design, folder, command)
    facts_file = folder / FACTS_FILE
    if facts_file.is_file():  # the roll authority is flown with the design's laws: it changes with them
        facts = json.loads(facts_file.read_text(encoding="utf-8"))
        facts["roll_authority"] = design["flown"]["roll_authority"]
        write_json(facts_file, null_if_not_finite(facts))
        written["facts"] = facts_file
    if as_json:
        typer.echo(json.dumps(design_json(design), indent=2))
        return
    typer.echo(f"{'loop':14s} {'speed':>5s} {'GM dB':>6s} {'PM deg':>6s} {'bw rad/s':>8s}")
    for loop in design["loops"]:
        typer.echo(f"{loop.loop:14s} {loop.speed:5.0f} {loop.gain_margin_db:6.1f} {loop.phase_margin_deg:6.1f} "
                   f"{loop.bandwidth_rad_s:8.2f}")
    for path in written.values():
        typer.echo(f"wrote {path}")
    if not all_margins_met(design):
        fail("some loop misses GM >= 6 dB or PM >= 45 deg (see the report)", code=1)
    if not flown_agrees(design):
        bad = [f"{c['loop']} at {c['speed']:g} m/s" for c in design["flown"]["checks"] if not c["agrees"]]
        fail(f"the flown responses disagree with the design: {', '.join(bad)} (see the report)", code=1)


@app.command()
def calibrate(
    aircraft: str = typer.Option("aerosonde-uav", "--aircraft",
                                 help="A shipped airframe (its model file under aircraft/ is rewritten; any other: "
                                      "aircraft prepare)."),
    record: Optional[str] = typer.Option(None, "--record", metavar="STEPS.PARQUET",
                                         help="A JSBSim run record to report the model's prediction errors on."),
    as_json: bool = typer.Option(False, "--json", help="Print the model file's content to stdout."),
) -> None:
    """Fit the reduced-order backend to JSBSim flights; write aircraft/NAME/design/reduced-order.json."""
    from harness.airframe.calibrate import calibrate as fit
    from harness.airframe.calibrate import prediction_errors, write_model
    from harness.airframe.model import AircraftError
    from harness.dynamics.reduced import ReducedOrderModel
    from harness.sinks.record import RecordError, read_record

    _shipped_folder(aircraft, "calibrate")
    if record is not None:
        try:
            _, metadata = read_record(Path(record), first=1)  # refuse a bad record before the flights
        except RecordError as error:
            fail(f"--record: {error}")
        if metadata.get("backend") != "jsbsim":
            fail(f"--record: {record}: a {metadata.get('backend')!r} record; the model's prediction errors are "
                 "measured on a JSBSim run record (evaluate --backend jsbsim --record)")
    try:
        data = fit(aircraft)
    except AircraftError as error:
        fail(f"--aircraft {aircraft}: {error}")
    except KeyboardInterrupt:
        fail("interrupted during the calibration flights; nothing written (the model file is as it was)", code=130)
    data["command"] = f"harness calibrate --aircraft {aircraft}"
    if record is not None:
        from harness.world.scenario import Scenario, resolve_params

        model = ReducedOrderModel(**data["model"])
        try:
            data["prediction"] = {"record": Path(record).name,
                                  **prediction_errors(Path(record), model, resolve_params(Scenario()))}
        except RecordError as error:
            fail(f"--record: {error}")
        except KeyboardInterrupt:
            fail("interrupted during the prediction errors; nothing written (the model file is as it was)", code=130)
    path = write_model(data, aircraft)
    if as_json:
        typer.echo(json.dumps(data, indent=2))
        return
    model = data["model"]
    typer.echo(f"{'speed':>6} {'ay omega':>9} {'zeta':>6} {'delay':>6} {'rms':>6}   {'V omega':>8} {'zeta':>6} "
               f"{'delay':>6} {'rms':>6}")
    for k, speed in enumerate(model["speeds"]):
        ay, sp, fit_row = model["ay"], model["speed"], data["fit"][k]
        typer.echo(f"{speed:6.1f} {ay['omega'][k]:9.3f} {ay['zeta'][k]:6.3f} {ay['delay_s'][k]:6.3f} "
                   f"{fit_row['ay_rms']:6.3f}   {sp['omega'][k]:8.3f} {sp['zeta'][k]:6.3f} {sp['delay_s'][k]:6.3f} "
                   f"{fit_row['speed_rms']:6.3f}")
    if "prediction" in data:
        for name in ("reduced", "pointmass"):
            errors = data["prediction"][name]
            typer.echo(f"{name:>9}: position error one step median {errors['one_step']['median_m']:.2f} m "
                       f"(p90 {errors['one_step']['p90_m']:.2f}), 2 s median {errors['2_s']['median_m']:.2f} m "
                       f"(p90 {errors['2_s']['p90_m']:.2f})")
    typer.echo(f"wrote {path}")


@airframe_app.command("envelope")
def airframe_envelope(
    aircraft: str = typer.Option("aerosonde-uav", "--aircraft", metavar="NAME|PATH",
                                 help="A shipped airframe's name or a path to an aircraft folder."),
    speeds: str = typer.Option("18,20,24,28,32,35", "--speeds"),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Largest steady level-turn bank, load factor and R_min that trim at each speed."""
    from harness.airframe.model import AircraftError, turn_envelope

    try:
        rows = turn_envelope(aircraft, _floats(speeds, "--speeds", low=1.0, high=200.0))
    except AircraftError as error:
        fail(str(error))
    from harness.atomic import null_if_not_finite

    rows = null_if_not_finite(rows)  # strict JSON: what does not exist at that speed (no trim, no stall angle)
    if as_json:
        typer.echo(json.dumps(rows, indent=2, allow_nan=False))
        return

    def cell(value, text: str, width: int) -> str:
        return f"{'-':>{width}s}" if value is None else text

    typer.echo(f"{'speed':>6} {'max bank':>9} {'n':>6} {'R_min':>8} {'alpha':>7} {'stall margin':>13}")
    for r in rows:
        if r["max_bank_deg"] == 0.0 and r["radius_min"] is None:
            typer.echo(f"{r['speed']:6.1f}  no steady turn trims at this speed")
            continue
        typer.echo(f"{r['speed']:6.1f} {r['max_bank_deg']:8.0f}° {r['load_factor']:6.2f} "
                   + cell(r["radius_min"], f"{r['radius_min'] or 0:7.1f}m", 8) + " "
                   + cell(r["alpha_deg"], f"{r['alpha_deg'] or 0:6.1f}°", 7) + " "
                   + cell(r["stall_margin_deg"], f"{r['stall_margin_deg'] or 0:12.1f}°", 13))


@aircraft_app.command("prepare")
def aircraft_prepare(
    src: str = typer.Argument(..., help="A JSBSim aircraft folder (SRC/NAME.xml and the files it names), or a "
                                        "shipped airframe's name."),
    out: Path = typer.Option(..., "--out", help="The flyable folder to write (must not exist)."),
    speeds: str = typer.Option("20,24,28,32", "--speeds",
                               help="Design speeds, m/s (at least two, increasing; the scenarios fly 20-32)."),
    as_json: bool = typer.Option(False, "--json", help="Print the summary (airframe.json and the checks)."),
) -> None:
    """Copy an aircraft, attach the harness's autopilot, measure it and design its gains (docs/aircraft.md)."""
    from harness.airframe.folder import AircraftError
    from harness.airframe.model import TrimError
    from harness.airframe.prepare import prepare

    grid = _floats(speeds, "--speeds", 5.0, 200.0)
    if len(grid) < 2 or sorted(grid) != grid or len(set(grid)) != len(grid):
        fail("--speeds: give at least two increasing airspeeds")
    command = f"harness aircraft prepare {src} --out {out} --speeds {','.join(f'{v:g}' for v in grid)}"
    log = (lambda text: typer.echo(text, err=True)) if as_json else typer.echo
    try:
        summary = prepare(src, out, grid, command=command, log=log)
    except (AircraftError, TrimError) as error:
        fail(str(error))
    except KeyboardInterrupt:
        fail(f"interrupted; nothing written ({out} does not exist)", code=130)
    if as_json:
        from harness.atomic import null_if_not_finite

        typer.echo(json.dumps(null_if_not_finite(summary), indent=2, allow_nan=False))
    else:
        facts = summary["facts"]
        typer.echo(f"wrote {summary['out']}: stall {facts['stall']['alpha_deg']:g} deg (CL_max "
                   f"{facts['stall']['cl_max']:.2f}), level trim {facts['level_trim_range']} m/s, engines "
                   f"{', '.join(facts['engine']['kinds']) or 'none'}")
        for check in summary["checks"]:
            verdict = "agrees" if check["agrees"] else "DISAGREES"
            typer.echo(f"  {check['loop']:14s} {check['speed']:5.0f} m/s  {verdict}")
    if not summary["margins_met"]:
        fail("some loop misses GM >= 6 dB or PM >= 45 deg (see design/design.md)", code=1)
    if summary["disagreements"]:
        fail(f"the flown responses disagree with the design: {', '.join(summary['disagreements'])} "
             "(see design/design.md)", code=1)
