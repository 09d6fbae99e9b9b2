"""``harness replay``, ``paper-check``, ``sweep`` and ``turn-sweep``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from harness.cli.common import (
    AIRCRAFT_HELP,
    MAX_SEED,
    POLICY_HELP,
    _check_rrd,
    _floats,
    _fly,
    _load_scenario,
    _matchup,
    _output_folder,
    _progress,
    _write_rrd,
    app,
    check_backend,
    check_episodes,
    check_workers,
    fail,
)


@app.command()
def replay(
    record: str = typer.Argument(..., help="A run record (steps.parquet), e.g. of a point-mass evaluation."),
    backend: str = typer.Option("jsbsim", "--backend", help="The backend that flies the recorded commands."),
    scenario: Optional[str] = typer.Option(None, "--scenario",
                                           help="Scenario for limits, airframe and home (default: the record's)."),
    out: Optional[str] = typer.Option(None, "--out", help="Folder for replay.json and replay.png."),
    workers: Optional[int] = typer.Option(None, "--workers",
                                          help="Processes for the recorded episodes (default: the cores; the "
                                               "figures do not depend on it)."),
    rrd: Optional[Path] = typer.Option(None, "--rrd", metavar="FILE",
                                       help="Also write a rerun recording: recorded and replayed paths side by side."),
    spawn: bool = typer.Option(False, "--spawn", help="With --rrd: open the rerun viewer on it."),
    aircraft: Optional[str] = typer.Option(None, "--aircraft", metavar="NAME|PATH", help=AIRCRAFT_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print replay.json to stdout."),
) -> None:
    """Fly a recorded run's commands open loop on another backend; path divergence against time."""
    from harness.analysis.replay import plot_replay
    from harness.analysis.replay import replay as run_replay
    from harness.sinks.record import RecordError, read_record
    from harness.world.scenario import ScenarioError, load_scenario

    check_backend(backend)
    check_workers(workers)
    _check_rrd(rrd)
    try:
        _, metadata = read_record(Path(record))
    except RecordError as error:
        fail(str(error))
    if scenario is not None:
        loaded = _load_scenario(scenario, aircraft)
    else:
        try:
            loaded = load_scenario(metadata.get("scenario") or "level0")
        except ScenarioError:
            loaded = _load_scenario("level0")
        if aircraft is not None:
            loaded = _load_scenario(loaded, aircraft)
    folder = _output_folder(out, ("replay.json",)) if out is not None else None
    try:
        from harness.rollout.parallel import default_workers

        paths = [] if rrd is not None else None
        result = _fly(run_replay, Path(record), backend, loaded,
                      workers=default_workers() if workers is None else workers, paths=paths)
    except KeyboardInterrupt:
        fail("interrupted; nothing written", code=130)
    if folder is not None:
        from harness.atomic import write_json

        plot_replay(result, folder / "replay.png")
        write_json(folder / "replay.json", result)
    if rrd is not None:
        from harness.analysis.replay import flown_frame

        recorded = read_record(Path(record))[0]
        name = metadata.get("scenario") or "run"
        _write_rrd(rrd, {f"{name}/recorded_{metadata.get('backend')}": (recorded, metadata),
                         f"{name}/replayed_{backend}": (flown_frame(paths, metadata.get("dt", 0.5)), metadata)},
                   spawn)
    if as_json:
        typer.echo(json.dumps(result, indent=2, allow_nan=False))
        return
    exceeds = result["median_exceeds"]

    def when(value):
        return "never" if value is None else f"after {value:g} s"

    at = min(3, len(result["time_s"]) - 1)  # 2 s in
    typer.echo(f"{result['episodes']} episodes replayed open loop on {backend}: median divergence "
               f"{result['position_divergence_m']['median'][at]:.1f} m at {result['time_s'][at]:g} s; exceeds "
               f"r_safe {when(exceeds['safe_radius_s'])}, the capture radius {when(exceeds['capture_radius_s'])}")


@app.command("paper-check")
def paper_check(
    folder: str = typer.Argument(..., help="The paper's published data (e.g. ../shared/paper-data)."),
    policy: str = typer.Option("policies/maddpg-cl", "--policy", help="The policy measured beside the paper."),
    episodes: int = typer.Option(200, "--episodes", min=1, max=100_000, help="Point-mass episodes per figure."),
    jsbsim_episodes: int = typer.Option(20, "--jsbsim-episodes", min=1, max=100_000,
                                        help="JSBSim episodes per level."),
    as_json: bool = typer.Option(False, "--json", help='Print {"claims": [...]} as JSON.'),
) -> None:
    """The paper's claims against its published data and the harness's own measurements."""
    from harness.analysis.paper_check import (
        PaperDataError,
        check,
        claims_markdown,
        harness_measurements,
        read_paper_data,
    )

    try:
        data = read_paper_data(Path(folder))
    except PaperDataError as error:
        fail(str(error))
    _matchup(_load_scenario("level3"), policy, {}, None, None)  # a bad policy fails before any work
    result = check(Path(folder), harness_measurements(policy, episodes, jsbsim_episodes), data=data)
    typer.echo(json.dumps(result, indent=2, allow_nan=False) if as_json else claims_markdown(result).rstrip())


@app.command("sweep")
def sweep_cmd(
    scenario: str = typer.Argument(..., help="Scenario file or the name of a shipped one."),
    policy: str = typer.Option(..., "--policy", help=POLICY_HELP),
    vary: str = typer.Option(..., "--vary", metavar="KEY=V1,V2,...",
                             help="A dotted scenario key and its values, e.g. jsbsim.wind.east_mps=0,3,6,9, "
                                  "params.laser_noise_m=0,10,20 or params.command_delay_steps=0,1,2."),
    backend: str = typer.Option("pointmass", "--backend"),
    episodes: int = typer.Option(100, "--episodes", min=1, help="Episodes per value (the same seeds)."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, max=MAX_SEED),
    out: Optional[str] = typer.Option(None, "--out", help="Folder for sweep.json and sweep.png."),
    workers: Optional[int] = typer.Option(None, "--workers",
                                          help="Processes for the episodes of every value (default: the cores; "
                                               "the results do not depend on it)."),
    target: Optional[str] = typer.Option(None, "--target", help="Override the target behaviour (as evaluate)."),
    aircraft: Optional[str] = typer.Option(None, "--aircraft", metavar="NAME|PATH", help=AIRCRAFT_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print sweep.json to stdout."),
) -> None:
    """Success@1/5/10 with Wilson intervals at each value of one scenario key."""
    from harness.analysis.sweep import parse_vary, plot_sweep, sweep, varied_all
    from harness.rollout.parallel import default_workers
    from harness.world.scenario import ScenarioError

    check_backend(backend)
    check_workers(workers)
    try:
        key, values = parse_vary(vary)
    except ValueError as error:
        fail(str(error))
    base = _load_scenario(scenario, aircraft)
    check_episodes(episodes * len(values))
    try:
        varied_all(base, key, values)
    except ScenarioError as error:
        fail(f"--vary {key}: {str(error).removeprefix('<dict>: ')}")
    base = _matchup(base, policy, {}, target, None)[0]  # a bad policy fails before any flies; --target applied
    folder = _output_folder(out, ("sweep.json",)) if out is not None else None
    seed = base.seed if seed is None else seed
    try:
        with _progress(episodes * len(values), f"{base.name} sweep [{backend}]") as bar:
            result = _fly(sweep, base, policy, key, values, episodes, seed, backend, progress=bar.update,
                          workers=default_workers() if workers is None else workers)
    except KeyboardInterrupt:
        fail("interrupted; nothing written", code=130)
    result["policy"] = policy
    if folder is not None:
        from harness.atomic import write_json

        plot_sweep(result, folder / "sweep.png")
        write_json(folder / "sweep.json", result)
    if as_json:
        typer.echo(json.dumps(result, indent=2, allow_nan=False))
        return
    for row in result["results"]:
        rates = "  ".join(f"success@{k} {row[f'success@{k}']['rate'] * 100:5.1f}%" for k in (1, 5, 10))
        typer.echo(f"{key}={row['value']}: {rates}")


@app.command("turn-sweep")
def turn_sweep(
    backend: str = typer.Option("pointmass", "--backend"),
    speeds: str = typer.Option("20,25,32", "--speeds", help="Comma-separated airspeeds, m/s."),
    ay: str = typer.Option("2.5,10", "--ay", help="Comma-separated lateral accelerations, m/s^2."),
    scenario: str = typer.Option("level0", "--scenario", help="Scenario whose parameters (limits, dt) apply."),
    aircraft: Optional[str] = typer.Option(None, "--aircraft", metavar="NAME|PATH", help=AIRCRAFT_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print the points as a JSON list."),
) -> None:
    """Hold constant turn commands and compare the fitted radius with V^2/a_y."""
    from harness.analysis.turn_sweep import pointmass_turn_sweep
    from harness.world.scenario import resolve_params

    check_backend(backend)
    speed_values, ay_values = _floats(speeds, "--speeds", 1.0, 200.0), _floats(ay, "--ay", 0.01, 100.0)
    loaded = _load_scenario(scenario, aircraft)
    if backend == "jsbsim":
        from harness.analysis.turn_sweep import jsbsim_turn_sweep

        rows = jsbsim_turn_sweep(loaded.jsbsim, speed_values, ay_values, home=loaded.home)
        if as_json:
            typer.echo(json.dumps(rows, indent=2))
            return
        typer.echo(f"{'speed':>6} {'ay':>6} {'radius':>8} {'V^2/ay':>8} {'error':>7} {'bank':>6} {'atan':>6} "
                   f"{'n':>6} {'1/cos':>6} {'beta':>6} {'dh_m':>6} {'stall':>6} {'rise_s':>6} {'os%':>6} {'T_eq':>6} "
                   f"{'beta_max':>8}  saturated")
        for r in rows:
            typer.echo(f"{r['speed']:6.1f} {r['ay']:6.2f} {r['radius']:8.2f} {r['radius_theory']:8.2f} "
                       f"{r['radius_error'] * 100:6.2f}% {r['bank_deg']:6.2f} {r['bank_theory_deg']:6.2f} "
                       f"{r['load_factor']:6.3f} {r['load_factor_theory']:6.3f} {r['sideslip_deg']:6.2f} "
                       f"{r['altitude_error_m']:6.2f} {r['stall_margin_deg']:6.1f} {r['rise_time_s']:6.2f} "
                       f"{r['overshoot_pct']:6.0f} {r['equivalent_lag_s']:6.2f} {r['max_sideslip_deg']:8.1f}  "
                       f"{','.join(r['saturated']) or '-'}")
        return
    if backend in ("continuous", "ideal"):
        fail(f"--backend {backend}: the turn sweep flies pointmass, reduced or jsbsim (the {backend} backend's "
             "turns are coordinated by construction: V^2 / a_y once its bank has settled)")
    params = resolve_params(loaded)
    fleet = None
    if backend == "reduced":
        from harness.dynamics.reduced import load_fleet

        def fleet(n: int):
            try:
                return load_fleet(params, n, loaded.jsbsim.aircraft, n_uavs=1)
            except ValueError as error:
                fail(str(error))
    rows = pointmass_turn_sweep(params, speed_values, ay_values, fleet=fleet)
    if as_json:
        typer.echo(json.dumps(rows, indent=2))
        return
    typer.echo(f"{'speed':>6} {'ay':>6} {'radius':>9} {'V^2/ay':>9} {'error':>7}  note")
    for row in rows:
        note = "saturated" if row["saturated"] else ""
        typer.echo(f"{row['speed']:6.1f} {row['ay']:6.2f} {row['radius']:9.2f} {row['radius_theory']:9.2f} "
                   f"{row['radius_error'] * 100:6.2f}%  {note}")
