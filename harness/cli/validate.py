"""``harness validate``: the same episodes on the point mass, the reduced-order model and JSBSim, for one
policy or several side by side."""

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
    _load_scenario,
    _matchup,
    _output_folder,
    _progress,
    _run_folder,
    _write_rrd,
    app,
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
    target_policy: Optional[str] = typer.Option(
        None, "--target-policy", metavar="FOLDER",
        help="The policy folder whose learned target every policy flies against (as evaluate). With several "
             "--policy the default is the first one's learned target, so that they are compared against one "
             "opponent; 'own' lets each fly its own co-trained target."),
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
    """Fly the same episodes on every backend of the loss budget: paired success, the budget, verdicts, report."""
    from harness.analysis.paper_check import PaperDataError, read_paper_data
    from harness.analysis.validate import validation_episodes
    from harness.rollout.parallel import disconnect_ray

    check_workers(workers)
    _check_rrd(rrd)
    if rrd is not None and len(policy) > 1:
        fail("--rrd: records one policy's validation; give one --policy, or none of --rrd")
    opponent = _common_opponent(policy, target, target_policy)
    # Everything each policy needs is checked before anything flies or --out is touched.
    plans = [_validation_plan(p, scenarios, aircraft, target, allow_envelope, sweeps, opponent) for p in policy]
    total = sum(validation_episodes(matchups, episodes, varies) for matchups, _, varies, _ in plans)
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
                   workers=workers, ray=ray, resume=resume, target_from=opponent)
    try:
        if ray is not None:
            from harness.rollout.parallel import ClusterError, connect_ray

            try:
                connect_ray(ray)  # before the folder is touched
            except ClusterError as error:
                fail(str(error))
        if len(policy) == 1:
            identity = {"schema": RUN_SCHEMA, "command": "validate", "scenarios": scenario_names, "policy": names[0],
                        "policy_source": policy[0], "episodes": episodes, "seed": seed, "target": target,
                        **({"target_policy": opponent} if opponent is not None else {})}
            folder = _run_folder(out, identity, resume)
            summary, written = _validate_policy(policy[0], plans[0], folder, identity, total, **options)
        else:
            identity = {"schema": RUN_SCHEMA, "command": "validate", "scenarios": scenario_names, "policies": labels,
                        "policy_sources": policy, "episodes": episodes, "seed": seed, "target": target,
                        "target_policy": opponent}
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
            summary, written = _write_comparison(summaries, labels, folder, _opponent_entry(target, opponent, plans))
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


def _has_learned_target(policy: str) -> bool:
    from harness.policies.actors import PolicyError, read_card

    if policy == "scripted" or not (Path(policy) / "card.yaml").is_file():
        return False
    try:
        actors = read_card(Path(policy)).get("actors")
    except PolicyError:
        return False  # the policy's own load says what is wrong
    return isinstance(actors, dict) and "target" in actors


def _common_opponent(policies: list[str], target: Optional[str], target_policy: Optional[str]) -> Optional[str]:
    """The policy folder whose learned target every policy flies against, or None (each its own, or
    the scenario's or --target's behaviour): --target-policy, else with several policies the first
    one's learned target (a comparison of pursuers against one opponent)."""
    if target_policy == "own":
        return None
    if target_policy is not None:
        if target not in (None, "learned"):
            fail(f"--target-policy: flies the learned target of {target_policy}; it cannot be combined with "
                 f"--target {target}")
        return target_policy
    if len(policies) > 1 and target is None and _has_learned_target(policies[0]):
        return policies[0]
    return None


def _opponent_entry(target: Optional[str], opponent: Optional[str], plans) -> dict:
    """What the policies of a comparison flew against (the summary's ``opponent``)."""
    if opponent is not None:
        return {"kind": "learned", "target_policy": opponent, "name": plans[0][3]}
    behaviours = sorted({m[0].target.behaviour for plan in plans for m in plan[0]})
    return {"kind": "own" if behaviours == ["learned"] else ",".join(behaviours), "target_policy": None,
            "name": None}


def _validation_plan(policy: str, scenarios: list[str], aircraft, target, allow_envelope: bool, sweeps: list[str],
                     target_from: Optional[str] = None):
    """One policy's matchups (scenario, pursuers and target: ``target_from``'s learned target when given)
    with their envelope exceedances and sweeps, every input checked (one line, exit 2) before anything flies."""
    matchups, exceeded = [], {}
    for name in scenarios:
        loaded, bundle, donor = _matchup(_load_scenario(name, aircraft), policy, {}, target, target_from)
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
    return matchups, exceeded, varies, donor  # donor: the card name of the folder whose learned target flies


def _validate_policy(policy: str, plan, folder: Path, identity: dict, total: int, episodes: int, seed, target,
                     turn_sweep: bool, paper_data, workers, ray, resume: bool, target_from: Optional[str] = None):
    """Fly one policy's validation into ``folder`` (its report, summary.json and every run's files)."""
    from harness.analysis.paper_check import PaperDataError
    from harness.analysis.report import write_report
    from harness.analysis.validate import envelope_exceedance_verdict
    from harness.analysis.validate import validate as run_validation
    from harness.atomic import null_if_not_finite, write_json
    from harness.rollout.parallel import ClusterError, default_workers

    matchups, exceeded, varies, _ = plan
    try:
        folder = _output_folder(str(folder))
        write_json(folder / "run.json", identity)
        with _progress(total, "validate") as bar:
            summary = _fly(run_validation, matchups, episodes, seed, folder, progress=bar.update,
                           turn_sweep=turn_sweep, sweeps=varies,
                           paper_data=None if paper_data is None else Path(paper_data), policy=policy,
                           workers=default_workers() if workers is None else workers, ray=ray, resume=resume,
                           target_from=target_from)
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


def _write_comparison(summaries: dict, labels: list[str], folder: Path, opponent: dict):
    """The side-by-side summary and report of several policies' validations in ``folder``."""
    from harness.analysis.report import write_comparison_report
    from harness.analysis.validate import compare_policies
    from harness.atomic import null_if_not_finite, write_json

    summary = null_if_not_finite({**compare_policies(summaries, labels, folder), "opponent": opponent})
    written = write_comparison_report(summary, folder)
    write_json(folder / "summary.json", summary)  # last: it marks the folder complete
    return summary, written
