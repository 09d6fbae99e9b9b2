"""``harness scenario check | schema | list``."""

from __future__ import annotations

import json

import typer

from harness.cli.common import (
    scenario_app,
)


@scenario_app.command("check")
def scenario_check(
    files: list[str] = typer.Argument(..., help="Scenario files to validate."),
    allow_envelope: bool = typer.Option(False, "--allow-envelope-exceedance",
                                        help="Report the airframe's envelope exceedances without failing."),
) -> None:
    """Validate scenario files and build what an evaluation would (initial geometry, the JSBSim
    airframe and its envelope against the scenario's); one line per file, exit 2 if any is bad."""
    from harness.airframe.envelope import check_envelope
    from harness.errors import InputError
    from harness.world.rules import check_buildable
    from harness.world.scenario import load_scenario, resolve_params

    bad = 0
    for name in files:
        try:
            loaded = load_scenario(name)
            check_buildable(loaded)
            exceeded = check_envelope(loaded, allow_envelope)
        except InputError as error:
            where = "" if str(error).startswith(str(name)) else f"{name}: "
            typer.echo(f"harness: error: {where}{error}", err=True)
            bad += 1
            continue
        params = resolve_params(loaded)
        typer.echo(f"{name}: ok (preset {loaded.preset}, level {loaded.level}, K {loaded.capture_steps}, "
                   f"a_y_max {params.ay_max:g} m/s^2, R_min {params.turn_radius_min:.0f} m, "
                   f"r_cap {params.capture_radius:g} m)" + (f"; envelope exceeded: {exceeded[0]}" if exceeded else ""))
    if bad:
        raise typer.Exit(2)


@scenario_app.command("schema")
def scenario_schema() -> None:
    """Print the scenario JSON Schema."""
    from harness.world.scenario import scenario_json_schema

    typer.echo(json.dumps(scenario_json_schema(), indent=2))


@scenario_app.command("list")
def scenario_list() -> None:
    """List the shipped scenarios."""
    from harness.world.scenario import load_scenario, shipped_scenarios

    for path in shipped_scenarios():
        loaded = load_scenario(path)
        typer.echo(f"{path.stem:28s} {loaded.description or ''}")
