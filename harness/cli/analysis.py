"""``harness validate``, ``replay``, ``paper-check``, ``sweep`` and ``turn-sweep``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from harness.cli.common import (
    AIRCRAFT_HELP,
    ALLOW_ENVELOPE_HELP,
    MAX_SEED,
    POLICY_HELP,
    _check_buildable,
    _check_envelope,
    _check_rrd,
    _floats,
    _fly,
    _load_scenario,
    _matchup,
    _output_folder,
    _progress,
    _run_folder,
    _write_rrd,
    app,
    check_backend,
    check_episodes,
    check_workers,
    fail,
)


@app.command()
def validate(
    scenarios: list[str] = typer.Argument(..., help="Scenario files or names of shipped ones (e.g. level1 level3)."),
    policy: list[str] = typer.Option(..., "--policy", help=POLICY_HELP + " Repeat it for several policies side by "
                                                                          "side: each on the same episodes, "
                                                                          "compared with the first."),
    episodes: int = typer.Option(50, "--episodes", min=1, help="Episodes per scenario and backend."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, max=MAX_SEED,
                                       help="Base seed (default: each scenario's)."),
    out: str = typer.Option(..., "--out", help="Folder for the report, the summary and every run's files."),
    target: Optional[str] = typer.Option(None, "--target", help="Override the target behaviour (as evaluate)."),
    sweep: bool = typer.Option(True, "--turn-sweep/--no-turn-sweep",
                               help="Fly the JSBSim turn sweep (6 points) for the radius checks."),
    sweeps: list[str] = typer.Option([], "--sweep", metavar="KEY=V1,V2,...",
                                     help="A robustness sweep on JSBSim of the first scenario (repeatable), as "
                                          "harness sweep --vary."),
    paper_data: Optional[str] = typer.Option(None, "--paper-data", metavar="DIR",
                                             help="The paper's published data: the paper-check table in the report."),
    workers: Optional[int] = typer.Option(None, "--workers",
                                          help="Processes for each backend's episodes (default: the cores; as "
                                               "evaluate's, the files do not depend on it)."),
    ray: Optional[str] = typer.Option(None, "--ray", metavar="ADDRESS|auto|local",
                                      help="Fly each backend's shards as Ray tasks (as evaluate --ray)."),
    resume: bool = typer.Option(False, "--resume",
                                help="Continue the interrupted validation in --out: fly only the missing episodes."),
    rrd: Optional[Path] = typer.Option(None, "--rrd", metavar="FILE",
                                       help="Also write a rerun recording: every backend's first episodes, side "
                                            "by side (one policy)."),
    spawn: bool = typer.Option(False, "--spawn", help="With --rrd: open the rerun viewer on it."),
    allow_envelope: bool = typer.Option(False, "--allow-envelope-exceedance", help=ALLOW_ENVELOPE_HELP),
    aircraft: Optional[str] = typer.Option(None, "--aircraft", metavar="NAME|PATH", help=AIRCRAFT_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print summary.json to stdout."),
) -> None:
    """Fly the same episodes on the point mass and on JSBSim; paired success, tracking, verdicts, report."""
    from harness.analysis.paper_check import PaperDataError, read_paper_data
    from harness.analysis.validate import validation_episodes
    from harness.rollout.parallel import disconnect_ray

    check_workers(workers)
    _check_rrd(rrd)
    if rrd is not None and len(policy) > 1:
        fail("--rrd: records one policy's validation; give one --policy, or none of --rrd")
    # Everything each policy needs is checked before anything flies or --out is touched.
    plans = [_validation_plan(p, scenarios, aircraft, target, allow_envelope, sweeps) for p in policy]
    total = sum(validation_episodes(matchups, episodes, varies) for matchups, _, varies in plans)
    check_episodes(total, option="--episodes (times the policies, scenarios, backends and sweep values)")
    if paper_data is not None:
        try:
            read_paper_data(Path(paper_data))  # a bad folder is refused before the output folder is touched
        except PaperDataError as error:
            fail(f"--paper-data: {error}")
    names = [plan[0][0][1].name for plan in plans]
    labels = _policy_labels(names)
    from harness.rollout.runs import RUN_SCHEMA

    scenario_names = [m[0].name for m in plans[0][0]]
    options = dict(episodes=episodes, seed=seed, target=target, turn_sweep=sweep, paper_data=paper_data,
                   workers=workers, ray=ray, resume=resume)
    try:
        if ray is not None:
            from harness.rollout.parallel import ClusterError, connect_ray

            try:
                connect_ray(ray)  # before the folder is touched
            except ClusterError as error:
                fail(str(error))
        if len(policy) == 1:
            identity = {"schema": RUN_SCHEMA, "command": "validate", "scenarios": scenario_names, "policy": names[0],
                        "policy_source": policy[0], "episodes": episodes, "seed": seed, "target": target}
            folder = _run_folder(out, identity, resume)
            summary, written = _validate_policy(policy[0], plans[0], folder, identity, total, **options)
        else:
            identity = {"schema": RUN_SCHEMA, "command": "validate", "scenarios": scenario_names, "policies": labels,
                        "policy_sources": policy, "episodes": episodes, "seed": seed, "target": target}
            folder = _run_folder(out, identity, resume)
            folder = _output_folder(str(folder))
            from harness.atomic import write_json

            write_json(folder / "run.json", identity)
            summaries = {}
            for label, source, plan in zip(labels, policy, plans):
                sub = {**identity, "policy": label, "policy_source": source}
                for key in ("policies", "policy_sources"):
                    sub.pop(key)
                sub_folder = _run_folder(str(folder / label), sub, resume)
                summaries[label], _ = _validate_policy(source, plan, sub_folder, sub, total, **options)
            summary, written = _write_comparison(summaries, labels, folder)
    finally:
        disconnect_ray()
    if rrd is not None:
        from harness.sinks.record import read_record
        from harness.sinks.rerun import MAX_EPISODES as RRD_EPISODES

        _write_rrd(rrd, {f"{entry['scenario']}/{backend}":
                         read_record(folder / entry["scenario"] / backend / "steps.parquet", first=RRD_EPISODES)
                         for entry in summary["scenarios"] for backend in entry["backends"]}, spawn)
    if as_json:
        typer.echo(json.dumps(summary, indent=2, allow_nan=False))
        return
    from harness.analysis.report import paired_cell

    for label in labels if len(policy) > 1 else [None]:
        one = summary if label is None else summary["validations"][label]
        for entry in one["scenarios"]:
            p = entry["paired"]["success@10"]
            pm, js = (entry["backends"][b]["success@10"]["rate"] * 100 for b in ("pointmass", "jsbsim"))
            typer.echo(f"{'' if label is None else label + ': '}{entry['scenario']}: success@10 point mass "
                       f"{pm:.1f} %, JSBSim {js:.1f} % (paired difference {paired_cell(p)}, parity "
                       f"{p['parity'] or 'not judged: one distinct episode'})")
        failed = [v["check"] for v in one["verdicts"] if v["holds"] is False]
        typer.echo(f"{'' if label is None else label + ': '}{len(one['verdicts'])} verdicts, {len(failed)} do not hold")
    for scenario, rows in summary.get("comparison", {}).items():
        for row in rows:
            c = row["jsbsim"]["success@10"]
            typer.echo(f"{scenario}: JSBSim success@10 {row['b']} minus {row['a']}: {paired_cell(c)}")
    typer.echo(f"report: {written['report_html']}")


def _policy_labels(names: list[str]) -> list[str]:
    """Each policy's folder name under --out: its card's name, numbered where two share one."""
    labels, seen = [], {}
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        labels.append(name if seen[name] == 1 else f"{name}-{seen[name]}")
    return labels


def _validation_plan(policy: str, scenarios: list[str], aircraft, target, allow_envelope: bool, sweeps: list[str]):
    """One policy's matchups (scenario, pursuers and target) with their envelope exceedances and
    sweeps, every input checked (one line, exit 2) before anything flies."""
    matchups, exceeded = [], {}
    for name in scenarios:
        loaded, bundle, _ = _matchup(_load_scenario(name, aircraft), policy, {}, target, None)
        _check_buildable(loaded)
        exceeded[loaded.name] = _check_envelope(loaded, allow_envelope)
        matchups.append((loaded, bundle))
    names = [m[0].name for m in matchups]
    if len(set(names)) != len(names):
        fail(f"scenarios: {', '.join(names)}: each scenario once (their folders are named after them)")
    from harness.analysis.sweep import parse_vary, varied_all
    from harness.world.scenario import ScenarioError

    varies = []
    for text in sweeps:
        try:
            key, values = parse_vary(text)
            varied_all(matchups[0][0], key, values)
        except (ValueError, ScenarioError) as error:
            fail(f"--sweep: {str(error).removeprefix('--vary: ').removeprefix('<dict>: ')}")
        varies.append((key, values))
    return matchups, exceeded, varies


def _validate_policy(policy: str, plan, folder: Path, identity: dict, total: int, episodes: int, seed, target,
                     turn_sweep: bool, paper_data, workers, ray, resume: bool):
    """Fly one policy's validation into ``folder`` (its report, summary.json and every run's files)."""
    from harness.analysis.paper_check import PaperDataError
    from harness.analysis.report import write_report
    from harness.analysis.validate import envelope_exceedance_verdict
    from harness.analysis.validate import validate as run_validation
    from harness.atomic import null_if_not_finite, write_json
    from harness.rollout.parallel import ClusterError, default_workers

    matchups, exceeded, varies = plan
    try:
        folder = _output_folder(str(folder))
        write_json(folder / "run.json", identity)
        with _progress(total, "validate") as bar:
            summary = _fly(run_validation, matchups, episodes, seed, folder, progress=bar.update,
                           turn_sweep=turn_sweep, sweeps=varies,
                           paper_data=None if paper_data is None else Path(paper_data), policy=policy,
                           workers=default_workers() if workers is None else workers, ray=ray, resume=resume)
    except ClusterError as error:
        fail(str(error))
    except PaperDataError as error:  # changed since it was read above
        fail(f"--paper-data: {error}")
    except KeyboardInterrupt:
        fail(f"interrupted; every finished episode is kept in {folder}: continue with --resume", code=130)
    summary["envelope_exceedances"] = {name: problems for name, problems in exceeded.items() if problems}
    summary["verdicts"] += [envelope_exceedance_verdict(name, problems) for name, problems in exceeded.items()]
    written = write_report(summary, folder)
    summary = null_if_not_finite(summary)  # strict JSON: what an airframe could not fly has no figure (null)
    write_json(folder / "summary.json", summary)  # last: it marks the folder complete
    return summary, written


def _write_comparison(summaries: dict, labels: list[str], folder: Path):
    """The side-by-side summary and report of several policies' validations in ``folder``."""
    from harness.analysis.report import write_comparison_report
    from harness.analysis.validate import compare_policies
    from harness.atomic import null_if_not_finite, write_json

    summary = null_if_not_finite(compare_policies(summaries, labels, folder))
    written = write_comparison_report(summary, folder)
    write_json(folder / "summary.json", summary)  # last: it marks the folder complete
    return summary, written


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
