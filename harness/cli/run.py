"""``harness evaluate`` and ``harness crossplay``: fly episodes, write the run folder."""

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
    _fly,
    _fly_run,
    _load_scenario,
    _matchup,
    _output_folder,
    _progress,
    _report_errors,
    _run_folder,
    _write_rrd,
    app,
    check_backend,
    check_episodes,
    check_workers,
    fail,
    parse_teacher_settings,
)


@app.command()
def evaluate(
    scenario: str = typer.Argument(..., help="Scenario YAML file, or the name of a shipped one (e.g. level0)."),
    policy: str = typer.Option("scripted", "--policy", help=POLICY_HELP),
    backend: str = typer.Option("pointmass", "--backend", help="Dynamics backend for the fixed-wing UAVs."),
    episodes: int = typer.Option(100, "--episodes", min=1, help="Number of episodes."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, max=MAX_SEED,
                                       help="Base seed (default: the scenario's); episode j uses seed+j."),
    out: Optional[str] = typer.Option(None, "--out", help="Folder for episodes.jsonl and summary.json."),
    batch: Optional[int] = typer.Option(None, "--batch", min=1,
                                        help="Environments stepped at once (results do not depend on it; default "
                                             "256, 48 on jsbsim)."),
    as_json: bool = typer.Option(False, "--json", help="Print summary.json to stdout."),
    target: Optional[str] = typer.Option(None, "--target",
                                         help="Override the scenario's target.behaviour: learned (the policy's "
                                              "own target actor), evader (scripted) or stationary."),
    scripted: list[str] = typer.Option([], "--scripted", metavar="KEY=VALUE",
                                       help="A setting of the scripted pursuers (repeatable, with --policy "
                                            "scripted), e.g. orbit_exponent=3; the keys are --teacher's."),
    target_from: Optional[str] = typer.Option(None, "--target-policy", metavar="DIR",
                                              help="Fly the target with this policy folder's learned target actor "
                                                   "(implies --target learned), e.g. scripted pursuers against "
                                                   "policies/maddpg-cl's target."),
    record: bool = typer.Option(False, "--record",
                                help="Also write the run record DIR/steps.parquet (one row per vehicle per step)."),
    workers: Optional[int] = typer.Option(None, "--workers",
                                          help="Processes to spread the episodes over (default: the machine's "
                                               "cores; small runs stay in one). Results do not depend on it."),
    ray: Optional[str] = typer.Option(None, "--ray", metavar="ADDRESS|auto|local",
                                      help="Fly the shards as Ray tasks: on the cluster at ADDRESS, the one "
                                           "'ray start' runs here (auto), or a Ray started for this run (local)."),
    resume: bool = typer.Option(False, "--resume",
                                help="Continue the interrupted run in --out: fly only the episodes it lacks."),
    rrd: Optional[Path] = typer.Option(None, "--rrd", metavar="FILE",
                                       help="Also write a rerun recording of the first episodes (docs/rerun.md)."),
    allow_envelope: bool = typer.Option(False, "--allow-envelope-exceedance", help=ALLOW_ENVELOPE_HELP),
    aircraft: Optional[str] = typer.Option(None, "--aircraft", metavar="NAME|PATH", help=AIRCRAFT_HELP),
    spawn: bool = typer.Option(False, "--spawn", help="With --rrd: open the rerun viewer on it."),
) -> None:
    """Run episodes of a scenario and report success@1/5/10 with Wilson 95 % intervals."""
    from harness.analysis.metrics import SUCCESS_KS, run_header, summarise
    from harness.rollout.runs import RunSpec

    check_backend(backend)
    check_episodes(episodes)
    check_workers(workers)
    if scripted and policy != "scripted":
        fail("--scripted: sets the scripted pursuers; use it with --policy scripted")
    if record and out is None:
        fail("--record: writes DIR/steps.parquet; give --out DIR")
    if resume and out is None:
        fail("--resume: continues the run in --out DIR; give --out DIR")
    settings = parse_teacher_settings(scripted, option="--scripted")
    loaded, bundle, donor_name = _matchup(_load_scenario(scenario, aircraft), policy, settings, target, target_from)
    _check_buildable(loaded, backend)
    exceeded = _check_envelope(loaded, allow_envelope) if backend == "jsbsim" else []
    base_seed = loaded.seed if seed is None else seed
    _check_rrd(rrd)
    spec = RunSpec(loaded, policy, backend, base_seed, settings, target, target_from, batch, record or rrd is not None)
    identity = spec.identity("evaluate", episodes, bundle.name)
    folder = _run_folder(out, identity, resume) if out is not None else None
    outcome = _fly_run(spec, episodes, folder, workers, ray, resume, identity,
                       f"{loaded.name or 'scenario'} [{backend}]")
    results = outcome.results
    if rrd is not None:
        from harness.sinks.rerun import MAX_EPISODES as RRD_EPISODES

        drawn = outcome.record_table(first=RRD_EPISODES)  # the episodes the recording shows, read before the merge
    summary = summarise(results, outcome.wall_s)
    summary = {**run_header(loaded, bundle.name, backend, base_seed), **summary}
    if policy == "scripted":
        summary["scripted_settings"] = settings
    if target_from is not None:
        summary["target_policy"] = donor_name
    if exceeded:
        summary["envelope_exceedances"] = exceeded
    summary["record"] = "steps.parquet" if record and not outcome.errors else None
    summary["errors"] = outcome.errors
    if folder is not None:
        from harness.atomic import write_json
        from harness.rollout.runs import finish_folder

        finish_folder(folder, outcome, bundle.name, record=record)
        write_json(folder / "summary.json", summary)  # last: it marks the folder complete
    if rrd is not None and drawn is not None:  # --rrd alone: no steps.parquet
        _write_rrd(rrd, {f"{loaded.name or 'run'}/{backend}": (drawn, json.loads(drawn.schema.metadata[b"harness"]))},
                   spawn)
    if as_json:
        typer.echo(json.dumps(summary, indent=2, allow_nan=False))
    else:
        def rate(k: int) -> str:
            entry = summary[f"success@{k}"]
            return (f"success@{k} {entry['rate'] * 100:5.1f}% "
                    f"[{entry['ci_low'] * 100:.1f}, {entry['ci_high'] * 100:.1f}]")

        rates = "  ".join(rate(k) for k in SUCCESS_KS)
        causes = ", ".join(f"{c} {n}" for c, n in summary["failure_causes"].items() if n) or "none"
        typer.echo(f"{loaded.name}: {episodes} episodes, {rates}")
        typer.echo(f"failures: {causes}; target mean speed {summary['mean_target_speed']:.1f} m/s; "
                   f"{summary['episodes_per_s']:.0f} episodes/s"
                   + (f"; wrote {folder}/summary.json" if folder is not None else ""))
    _report_errors(outcome, folder)


@app.command()
def crossplay(
    scenario: str = typer.Argument(..., help="Scenario YAML file, or the name of a shipped one (e.g. level3)."),
    pursuers: list[str] = typer.Option(
        ..., "--pursuers", metavar="SPEC",
        help="One row per option: 'scripted', 'scripted:KEY=VALUE,...' (the --scripted settings of "
             "evaluate) or a policy folder."),
    targets: list[str] = typer.Option(
        ..., "--targets", metavar="SPEC",
        help="One column per option: stationary, evader (scripted), own (each row's own learned target; "
             "none for scripted rows) or a policy folder whose learned target flies."),
    episodes: int = typer.Option(1000, "--episodes", min=1, help="Episodes per pair."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, max=MAX_SEED,
                                       help="Base seed (default: the scenario's); every pair flies the same seeds."),
    backend: str = typer.Option("pointmass", "--backend", help="Dynamics backend for the fixed-wing UAVs."),
    batch: Optional[int] = typer.Option(None, "--batch", min=1,
                                        help="Environments stepped at once (default 256, 48 on jsbsim)."),
    out: Optional[str] = typer.Option(None, "--out", help="Folder for crossplay.json and crossplay.md."),
    workers: Optional[int] = typer.Option(None, "--workers",
                                          help="Processes for every pair's episodes (default: the cores; the "
                                               "table does not depend on it)."),
    aircraft: Optional[str] = typer.Option(None, "--aircraft", metavar="NAME|PATH", help=AIRCRAFT_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print crossplay.json to stdout."),
) -> None:
    """Fly every pursuers against every target on the same episodes; a table of success@10 per pair.

    Success against a bundle's own target measures the pair; crossing pursuers and targets tells
    which side a figure owes to (the README's shipped cross-play table is this command's output).
    """

    from harness.rollout.crossplay import crossplay_matchups, crossplay_table, fly_crossplay
    from harness.rollout.matchup import MatchupError

    check_backend(backend)
    check_episodes(episodes * len(pursuers) * len(targets), option="--episodes (times the pairs)")
    check_workers(workers)
    base = _load_scenario(scenario, aircraft)
    seed = base.seed if seed is None else seed
    try:
        matchups = crossplay_matchups(base, pursuers, targets)
    except MatchupError as error:
        fail(str(error))
    out_folder = _output_folder(out, ("crossplay.json",)) if out is not None else None
    try:
        with _progress(episodes * len(pursuers) * len(targets), f"{base.name or 'scenario'} crossplay [{backend}]") \
                as bar:
            from harness.rollout.parallel import default_workers

            report = _fly(fly_crossplay, base, pursuers, targets, matchups, episodes, seed, backend, batch,
                          progress=bar.update, workers=default_workers() if workers is None else workers)
    except KeyboardInterrupt:
        fail("interrupted; nothing written (rerun to start over)", code=130)
    table = crossplay_table(report)
    if out_folder is not None:
        from harness.atomic import write_json, write_text

        write_text(out_folder / "crossplay.md", table)
        write_json(out_folder / "crossplay.json", report)  # last: it marks the folder complete
    typer.echo(json.dumps(report, indent=2, allow_nan=False) if as_json else table.rstrip("\n"))
