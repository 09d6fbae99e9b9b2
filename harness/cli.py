"""The ``harness`` command line."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Optional

import typer
import typer.core


class _OneLineErrors(typer.core.TyperGroup):
    """Usage errors (a value out of range, a missing option, an unknown command) as one line, like
    every other error of the harness, instead of the CLI library's usage box; exit code 2."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        # The click that typer runs on (typer >= 0.24 vendors its own as typer._click).
        errors = (getattr(typer.core, "_click", None) or __import__("click")).exceptions
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            code = super().main(*args, standalone_mode=False, **kwargs)
        except errors.NoArgsIsHelpError as error:
            error.show()  # bare `harness` or a bare group: its help
            sys.exit(error.exit_code)
        except errors.UsageError as error:
            path = error.ctx.command_path if error.ctx else ""
            where = path.partition(" ")[2] + ": " if " " in path else ""  # the command, without "harness"
            typer.echo(f"harness: error: {where}{error.format_message()}", err=True)
            sys.exit(2)
        except errors.ClickException as error:
            typer.echo(f"harness: error: {error.format_message()}", err=True)
            sys.exit(error.exit_code)
        except errors.Abort:
            sys.exit(130)
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(cls=_OneLineErrors, no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
                  help="Evaluation harness for fixed-wing UAV encirclement policies (point mass and JSBSim).")
scenario_app = typer.Typer(no_args_is_help=True, help="Validate and describe scenario files.")
bench_app = typer.Typer(no_args_is_help=True, help="Throughput benchmarks (figures, not tests).")
policy_app = typer.Typer(no_args_is_help=True, help="Inspect and export policy folders.")
app.add_typer(scenario_app, name="scenario")
app.add_typer(bench_app, name="bench")
app.add_typer(policy_app, name="policy")
airframe_app = typer.Typer(no_args_is_help=True, help="JSBSim airframes: trim and turn envelope.")
app.add_typer(airframe_app, name="airframe")
autopilot_app = typer.Typer(no_args_is_help=True, help="Autopilot design from the airframe's linearisation.")
app.add_typer(autopilot_app, name="autopilot")
record_app = typer.Typer(no_args_is_help=True, help="Run records: conversions for ground tools.")
app.add_typer(record_app, name="record")

def fail(message: str, code: int = 2) -> None:
    """One line on stderr and a non-zero exit: the CLI's answer to bad input."""
    typer.echo(f"harness: error: {message}", err=True)
    raise typer.Exit(code)


def _floats(text: str, option: str, low: float = -math.inf, high: float = math.inf) -> list[float]:
    """Comma-separated finite numbers within [low, high]; a one-line error naming ``option`` otherwise."""
    try:
        values = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        fail(f"{option}: expected comma-separated numbers, got {text!r}")
    if not values:
        fail(f"{option}: no values given")
    if not all(math.isfinite(v) and low <= v <= high for v in values):
        fail(f"{option}: expected finite numbers from {low:g} to {high:g}, got {text!r}")
    return values


MAX_EPISODES = 10_000_000  # a bound on --episodes: larger runs are several runs


def check_backend(backend: str, option: str = "--backend") -> None:
    from harness.dynamics import BACKENDS

    if backend not in BACKENDS:
        fail(f"{option}: unknown backend {backend!r}; available: {', '.join(BACKENDS)}")


MAX_WORKERS = 256


def check_workers(workers: Optional[int]) -> None:
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        fail(f"--workers: expected a number of processes from 1 to {MAX_WORKERS}, got {workers}")


def check_episodes(episodes: int, option: str = "--episodes") -> None:
    if episodes > MAX_EPISODES:
        fail(f"{option}: {episodes} is more than {MAX_EPISODES}; split the run (seeds are per episode)")


def _output_folder(out: str, results: tuple[str, ...] = ("summary.json",)) -> Path:
    """Check --out before any work; remove the previous run's completion marker (``summary.json``)
    so that an interrupted rerun never leaves old results looking current."""
    from harness.atomic import check_output_folder

    try:
        folder = check_output_folder(Path(out) if out else "")
    except ValueError as error:
        fail(str(error))
    for name in results:
        (folder / name).unlink(missing_ok=True)
    return folder


def _fly(run, *args, **kwargs):
    """Run episodes; a failure the inputs caused (an aircraft that will not load or trim) becomes a
    one-line error."""
    from harness.airframe.model import AircraftError, TrimError
    from harness.dynamics.reduced import ModelError
    from harness.policies.actors import PolicyError
    from harness.rollout.matchup import MatchupError
    from harness.rollout.runs import RunError
    from harness.world.scenario import ScenarioError

    try:
        return run(*args, **kwargs)
    except (AircraftError, TrimError, ScenarioError, ModelError, MatchupError, PolicyError) as error:
        fail(str(error))
    except RunError as error:  # episodes that failed twice: not the input's fault, and not silent
        fail(str(error), code=1)


def _check_buildable(loaded) -> None:
    """What flying would find wrong with the scenario (geometry that cannot be drawn, an airframe
    that will not load), found before any output folder is touched."""
    from harness.airframe.model import AircraftError
    from harness.world.rules import check_buildable
    from harness.world.scenario import ScenarioError

    try:
        check_buildable(loaded)
    except (ScenarioError, AircraftError) as error:
        fail(str(error))


def _load_scenario(source: str):
    from harness.world.scenario import ScenarioError, load_scenario

    try:
        return load_scenario(source)
    except ScenarioError as error:
        fail(str(error))


def _progress(total: int, description: str):
    from tqdm import tqdm

    return tqdm(total=total, desc=description, unit="ep", file=sys.stderr, disable=None, dynamic_ncols=True)


def _matchup(loaded, policy: str, settings: dict, target: Optional[str], target_from: Optional[str],
             options: tuple[str, str, str] = ("", "--target", "--target-policy")):
    from harness.rollout.matchup import MatchupError, build_matchup

    try:
        matchup = build_matchup(loaded, policy, settings, target, target_from, options)
    except MatchupError as error:
        fail(str(error))
    return matchup.scenario, matchup.bundle, matchup.target_policy


@app.command()
def evaluate(
    scenario: str = typer.Argument(..., help="Scenario YAML file, or the name of a shipped one (e.g. level0)."),
    policy: str = typer.Option("scripted", "--policy", help="'scripted' or a policy folder."),
    backend: str = typer.Option("pointmass", "--backend", help="Dynamics backend for the fixed-wing UAVs."),
    episodes: int = typer.Option(100, "--episodes", min=1, help="Number of episodes."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0,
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
    loaded, bundle, donor_name = _matchup(_load_scenario(scenario), policy, settings, target, target_from)
    _check_buildable(loaded)
    base_seed = loaded.seed if seed is None else seed
    _check_rrd(rrd)
    spec = RunSpec(loaded, policy, backend, base_seed, settings, target, target_from, batch, record or rrd is not None)
    identity = spec.identity("evaluate", episodes, bundle.name)
    folder = _run_folder(out, identity, resume) if out is not None else None
    outcome = _fly_run(spec, episodes, folder, workers, ray, resume, identity,
                       f"{loaded.name or 'scenario'} [{backend}]")
    results = outcome.results
    drawn = outcome.table
    if not record:
        outcome.table = None  # drawn for --rrd only: no steps.parquet
    summary = summarise(results, outcome.wall_s)
    summary = {**run_header(loaded, bundle.name, backend, base_seed), **summary}
    if policy == "scripted":
        summary["scripted_settings"] = settings
    if target_from is not None:
        summary["target_policy"] = donor_name
    summary["record"] = "steps.parquet" if record and not outcome.errors else None
    summary["errors"] = outcome.errors
    if folder is not None:
        from harness.atomic import write_json
        from harness.rollout.runs import finish_folder

        finish_folder(folder, outcome, bundle.name)
        write_json(folder / "summary.json", summary)  # last: it marks the folder complete
    if rrd is not None and drawn is not None:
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


def _check_output_file(path: Optional[Path], option: str, example: str) -> None:
    """An output file's folder can be written and the path is not a folder: checked before any work."""
    if path is None:
        return
    from harness.atomic import check_output_folder

    try:
        check_output_folder(path.parent if str(path.parent) else Path("."), option=option)
    except ValueError as error:
        fail(str(error))
    if path.is_dir():
        fail(f"{option}: {path} is a folder; give a file name (e.g. {example})")


def _check_rrd(rrd: Optional[Path]) -> None:
    _check_output_file(rrd, "--rrd", "run.rrd")


def _write_rrd(rrd: Path, runs: dict, spawn: bool = False, episodes: Optional[int] = None) -> None:
    """The rerun recording, written whole (temporary name, then renamed); --spawn opens the viewer."""
    from harness.atomic import atomic_path
    from harness.sinks.rerun import MAX_EPISODES, open_viewer, write_rrd

    with atomic_path(rrd) as tmp:
        logged = write_rrd(tmp, runs, max_episodes=episodes or MAX_EPISODES)
    typer.echo(f"wrote {rrd} ({logged['episodes']} episodes of {', '.join(logged['runs'])})", err=True)
    if spawn:
        why = open_viewer(rrd)
        if why is not None:
            typer.echo(f"harness: --spawn: {why}", err=True)


def _report_errors(outcome, folder: Optional[Path]) -> None:
    """Shards that failed twice: said on stderr, listed in the summary, exit 1."""
    if not outcome.errors:
        return
    missing = sum(len(e["episodes"]) for e in outcome.errors)
    first = outcome.errors[0]
    typer.echo(f"harness: error: {missing} episodes failed twice and are missing (first: episode "
               f"{first['episodes'][0]}: {first['error']}); the summary's errors list them"
               + (f"; fly them with --resume --out {folder}" if folder is not None else ""), err=True)
    raise typer.Exit(1)


def _run_folder(out: str, identity: dict, resume: bool) -> Path:
    """--out checked before any work; with --resume, the run it holds must be this one."""
    from harness.atomic import check_output_folder
    from harness.rollout.runs import RunError, check_resume

    try:
        folder = check_output_folder(Path(out) if out else "")
        if resume:
            check_resume(folder, identity)
    except (ValueError, RunError) as error:
        fail(str(error))
    return folder


def _fly_run(spec, episodes: int, folder: Optional[Path], workers: Optional[int], ray: Optional[str],
             resume: bool, identity: dict, description: str):
    """Fly a run with a progress bar (episodes, rate, time left, across workers); Ctrl-C keeps
    every finished episode in the folder and says how to continue."""
    from harness.rollout.parallel import ClusterError, default_workers, disconnect_ray
    from harness.rollout.runs import fly_run

    n_workers = default_workers() if workers is None else workers
    done = [0]
    start = time.perf_counter()
    try:
        with _progress(episodes, description) as bar:
            def advance(n: int) -> None:
                n = min(n, episodes - done[0])
                done[0] += n
                bar.update(n)

            try:
                outcome = _fly(fly_run, spec, episodes, folder, n_workers, ray, resume, identity, progress=advance)
            finally:
                disconnect_ray()
    except ClusterError as error:
        fail(str(error))
    except KeyboardInterrupt:
        if folder is None:
            fail(f"interrupted after {done[0]} of {episodes} episodes; nothing written (rerun to start over)",
                 code=130)
        from harness.rollout.runs import read_journal

        kept = len(read_journal(folder))
        fail(f"interrupted: {kept} of {episodes} episodes kept in {folder}; continue with --resume", code=130)
    outcome.wall_s = time.perf_counter() - start
    return outcome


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
    seed: Optional[int] = typer.Option(None, "--seed", min=0,
                                       help="Base seed (default: the scenario's); every pair flies the same seeds."),
    backend: str = typer.Option("pointmass", "--backend", help="Dynamics backend for the fixed-wing UAVs."),
    batch: Optional[int] = typer.Option(None, "--batch", min=1,
                                        help="Environments stepped at once (default 256, 48 on jsbsim)."),
    out: Optional[str] = typer.Option(None, "--out", help="Folder for crossplay.json and crossplay.md."),
    workers: Optional[int] = typer.Option(None, "--workers",
                                          help="Processes for every pair's episodes (default: the cores; the "
                                               "table does not depend on it)."),
    as_json: bool = typer.Option(False, "--json", help="Print crossplay.json to stdout."),
) -> None:
    """Fly every pursuers against every target on the same episodes; a table of success@10 per pair.

    Success against a bundle's own target measures the pair; crossing pursuers and targets tells
    which side a figure owes to (the README's shipped cross-play table is this command's output).
    """

    from harness.rollout.matchup import MatchupError, crossplay_matchups, crossplay_table, fly_crossplay

    check_backend(backend)
    check_episodes(episodes * len(pursuers) * len(targets), option="--episodes (times the pairs)")
    check_workers(workers)
    base = _load_scenario(scenario)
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


@app.command()
def validate(
    scenarios: list[str] = typer.Argument(..., help="Scenario files or names of shipped ones (e.g. level1 level3)."),
    policy: str = typer.Option(..., "--policy", help="'scripted' or a policy folder."),
    episodes: int = typer.Option(50, "--episodes", min=1, help="Episodes per scenario and backend."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, help="Base seed (default: each scenario's)."),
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
                                            "by side."),
    spawn: bool = typer.Option(False, "--spawn", help="With --rrd: open the rerun viewer on it."),
    as_json: bool = typer.Option(False, "--json", help="Print summary.json to stdout."),
) -> None:
    """Fly the same episodes on the point mass and on JSBSim; paired success, tracking, verdicts, report."""
    from harness.analysis.report import write_report
    from harness.analysis.validate import VALIDATION_BACKENDS
    from harness.analysis.validate import validate as run_validation
    from harness.rollout.parallel import ClusterError, disconnect_ray

    check_episodes(episodes * len(scenarios) * (len(VALIDATION_BACKENDS) + 1))
    check_workers(workers)
    _check_rrd(rrd)
    matchups = []
    for name in scenarios:
        loaded, bundle, _ = _matchup(_load_scenario(name), policy, {}, target, None)
        _check_buildable(loaded)
        matchups.append((loaded, bundle))
    names = [m[0].name for m in matchups]
    if len(set(names)) != len(names):
        fail(f"scenarios: {', '.join(names)}: each scenario once (their folders are named after them)")
    from harness.analysis.sweep import parse_vary, varied
    from harness.world.scenario import ScenarioError

    varies = []
    for text in sweeps:
        try:
            key, values = parse_vary(text)
            for value in values:
                varied(matchups[0][0], key, value)
        except (ValueError, ScenarioError) as error:
            fail(f"--sweep: {str(error).removeprefix('--vary: ').removeprefix('<dict>: ')}")
        varies.append((key, values))
    if paper_data is not None and not (Path(paper_data) / "result.xlsx").is_file():
        fail(f"--paper-data: {paper_data}: no result.xlsx; not the paper's published data folder")
    from harness.rollout.runs import RUN_SCHEMA

    identity = {"schema": RUN_SCHEMA, "command": "validate", "scenarios": names, "policy": matchups[0][1].name,
                "policy_source": policy, "episodes": episodes, "seed": seed, "target": target}
    folder = _run_folder(out, identity, resume)
    rows = None
    try:
        if ray is not None:
            from harness.rollout.parallel import connect_ray

            connect_ray(ray)  # before the folder is touched
        folder = _output_folder(str(folder))
        from harness.atomic import write_json as _write_json

        _write_json(folder / "run.json", identity)
        if sweep:
            from harness.analysis.turn_sweep import jsbsim_turn_sweep

            rows = jsbsim_turn_sweep(matchups[0][0].jsbsim, [20.0, 25.0, 32.0], [2.5, 10.0], home=matchups[0][0].home)
        with _progress(episodes * len(matchups) * len(VALIDATION_BACKENDS), "validate") as bar:
            from harness.rollout.parallel import default_workers

            summary = _fly(run_validation, matchups, episodes, seed, folder, progress=bar.update, sweep=rows,
                           policy=policy, workers=default_workers() if workers is None else workers, ray=ray,
                           resume=resume)
        if sweep:
            from harness.airframe.flight_tests import fly_step
            from harness.airframe.model import turn_envelope
            from harness.analysis.validate import envelope_verdicts
            from harness.world.scenario import resolve_params

            first = matchups[0][0]
            envelope = turn_envelope(first.jsbsim.aircraft, [20.0, 24.0, 28.0, 32.0])
            summary["envelope"] = envelope
            summary["verdicts"] += envelope_verdicts(envelope, resolve_params(first).ay_max)
            steps = []
            for point in rows:  # the sweep's step responses, for the report's plot (10 Hz samples)
                trace = fly_step(first.jsbsim, point["speed"], "ay", 0.0, point["ay"], 6.0, settle_s=0.0,
                                 home=first.home)
                steps.append({"speed": point["speed"], "ay": point["ay"], "t": trace.t[5::6].round(4).tolist(),
                              "ay_flown": trace.ay[5::6].round(4).tolist()})
            summary["turn_sweep_steps"] = steps
        if varies:
            from harness.analysis.sweep import sweep as run_sweep

            base = matchups[0][0]
            summary["sweeps"] = [_fly(run_sweep, base, policy, key, values, episodes,
                                      base.seed if seed is None else seed, "jsbsim",
                                      workers=default_workers() if workers is None else workers)
                                 for key, values in varies]
        if paper_data is not None:
            from harness.analysis.paper_check import check

            summary["paper_check"] = check(Path(paper_data), _paper_measure(policy, episodes, episodes))
    except ClusterError as error:
        fail(str(error))
    except KeyboardInterrupt:
        fail(f"interrupted; every finished episode is kept in {folder}: continue with --resume", code=130)
    finally:
        disconnect_ray()
    written = write_report(summary, folder)
    from harness.atomic import write_json

    write_json(folder / "summary.json", summary)  # last: it marks the folder complete
    if rrd is not None:
        from harness.sinks.record import read_record

        _write_rrd(rrd, {f"{entry['scenario']}/{backend}":
                         read_record(folder / entry["scenario"] / backend / "steps.parquet")
                         for entry in summary["scenarios"] for backend in entry["backends"]}, spawn)
    if as_json:
        typer.echo(json.dumps(summary, indent=2, allow_nan=False))
        return
    for entry in summary["scenarios"]:
        from harness.analysis.report import paired_cell

        p = entry["paired"]["success@10"]
        pm, js = (entry["backends"][b]["success@10"]["rate"] * 100 for b in ("pointmass", "jsbsim"))
        typer.echo(f"{entry['scenario']}: success@10 point mass {pm:.1f} %, JSBSim {js:.1f} % "
                   f"(paired difference {paired_cell(p)}, parity {p['parity'] or 'not judged: one distinct episode'})")
    failed = [v["check"] for v in summary["verdicts"] if v["holds"] is False]
    typer.echo(f"{len(summary['verdicts'])} verdicts, {len(failed)} do not hold; report: {written['report_html']}")


def _speed(text: str) -> Optional[float]:
    if text == "max":
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        fail(f"--speed: expected 'max' or a positive factor of real time (1.0 = real time), got {text!r}")
    return value


@app.command()
def stream(
    source: str = typer.Argument(..., help="A scenario (file or shipped name) to fly, or a run record (.parquet) "
                                           "to replay."),
    mavlink: Optional[str] = typer.Option(None, "--mavlink", metavar="URL",
                                          help="Where to send, e.g. udpout:127.0.0.1:14550 (QGroundControl's port)."),
    policy: str = typer.Option("scripted", "--policy", help="With a scenario: 'scripted' or a policy folder."),
    backend: str = typer.Option("pointmass", "--backend", help="With a scenario: the UAVs' dynamics."),
    episodes: int = typer.Option(1, "--episodes", min=1, help="With a scenario: episodes to fly and stream."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, help="With a scenario: base seed."),
    speed: str = typer.Option("1.0", "--speed", metavar="1.0|max|FACTOR",
                              help="Pace: 1.0 real time, FACTOR times real time, max as fast as it goes."),
    rate_hz: float = typer.Option(10.0, "--rate-hz", min=1.0, max=50.0, help="State messages per second of "
                                                                             "simulated time."),
    tlog: Optional[Path] = typer.Option(None, "--tlog", help="Also write what was sent as a .tlog."),
    signing_key: Optional[Path] = typer.Option(None, "--signing-key", metavar="FILE",
                                               help="Sign every packet (MAVLink 2): 32 raw bytes, 64 hex digits or "
                                                    "a passphrase."),
    record: bool = typer.Option(False, "--record", help="With a scenario: write DIR/steps.parquet of what was "
                                                        "streamed."),
    out: Optional[str] = typer.Option(None, "--out", help="Folder for --record."),
    rrd: Optional[Path] = typer.Option(None, "--rrd", metavar="FILE", help="Also write a rerun recording."),
    spawn: bool = typer.Option(False, "--spawn", help="With --rrd: open the rerun viewer on it."),
) -> None:
    """Stream a run to a ground station as MAVLink 2: one system per vehicle (docs/mavlink.md)."""
    from harness.sinks.mavlink import StreamError, read_signing_key
    from harness.sinks.record import RecordError, read_record

    pace = _speed(speed)
    _check_rrd(rrd)
    if mavlink is None and tlog is None:
        fail("--mavlink: give where to send (e.g. udpout:127.0.0.1:14550), or --tlog FILE to only write the log")
    if record and out is None:
        fail("--record: writes DIR/steps.parquet; give --out DIR")
    try:
        key = read_signing_key(signing_key) if signing_key is not None else None
        if mavlink is not None:
            from harness.sinks.mavlink import open_connection

            open_connection(mavlink, 255).close()  # the address is checked before anything flies
    except StreamError as error:
        fail(str(error))
    _check_output_file(tlog, "--tlog", "run.tlog")
    folder = _output_folder(out, ("steps.parquet",)) if out is not None else None
    if source.endswith(".parquet"):
        try:
            table, metadata = read_record(Path(source))
        except RecordError as error:
            fail(str(error))
        frame = table.to_pandas()
        chosen = sorted(frame["episode"].unique())
        source_episodes = ((frame[frame["episode"] == e], metadata) for e in chosen)
        total, flown = len(chosen), None
    else:
        check_backend(backend)
        check_episodes(episodes)
        loaded, bundle, _ = _matchup(_load_scenario(source), policy, {}, None, None)
        _check_buildable(loaded)
        flown = []
        source_episodes = _fly_each(loaded, bundle, backend, episodes, loaded.seed if seed is None else seed, flown,
                                    rate_hz)
        total = episodes
    from harness.sinks.mavlink import stream_episodes

    try:
        with _progress(total, "streaming") as bar:
            counts = _fly(stream_episodes, source_episodes, mavlink, rate_hz, pace, tlog, key, progress=bar.update)
    except StreamError as error:
        fail(str(error))
    except KeyboardInterrupt:
        fail("interrupted; the stream stopped" + (f" ({tlog} holds what was sent)" if tlog else ""), code=130)
    if flown is not None:  # what was streamed, as one run record
        from harness.sinks.record import merge_tables

        table = merge_tables(flown)
        metadata = json.loads(table.schema.metadata[b"harness"])
        if folder is not None:
            from harness.sinks.record import write_table

            write_table(table, folder / "steps.parquet", policy=bundle.name)
    if rrd is not None:
        run_name = f"{metadata.get('scenario') or 'run'}/{metadata.get('backend') or 'record'}"
        _write_rrd(rrd, {run_name: (table, metadata)}, spawn)
    typer.echo(f"streamed {counts['episodes']} episodes ({counts['messages']} messages, "
               f"{counts['sim_time_s']:.1f} s simulated)" + (f" to {mavlink}" if mavlink else "")
               + (f"; wrote {tlog}" if tlog else ""))


def _fly_each(loaded, bundle, backend: str, episodes: int, seed: int, flown: list, rate_hz: float):
    """Each episode flown as it is wanted (its results and record do not depend on the batch), its
    record rows, metadata and the aircraft's sub-step states (JSBSim) yielded for the stream; the
    tables gathered in ``flown``."""
    from harness.dynamics import SubstepSampling, make_backend
    from harness.rollout.runner import run_episodes
    from harness.sinks.mavlink import SubstepFeed
    from harness.sinks.record import StepRecorder
    from harness.world.scenario import resolve_params

    fleet = make_backend(backend, resolve_params(loaded), 1, loaded)
    if isinstance(fleet, SubstepSampling):
        fleet.sample_substeps(rate_hz)
    for episode in range(episodes):
        recorder, feed = StepRecorder(), SubstepFeed()
        run_episodes(loaded, bundle, 1, seed=seed, backend=fleet, hooks=[recorder, feed], episode_ids=[episode])
        table = recorder.table()
        flown.append(table)
        yield table.to_pandas(), json.loads(table.schema.metadata[b"harness"]), feed.samples


@record_app.command("to-tlog")
def record_to_tlog(
    record: str = typer.Argument(..., help="A run record (steps.parquet)."),
    out: Path = typer.Option(..., "--out", help="The .tlog to write."),
    rate_hz: float = typer.Option(10.0, "--rate-hz", min=1.0, max=50.0, help="State messages per simulated second."),
    signing_key: Optional[Path] = typer.Option(None, "--signing-key", metavar="FILE", help="Sign the packets."),
) -> None:
    """The .tlog a stream of the record would write (ending now), without streaming."""
    from harness.atomic import atomic_path
    from harness.sinks.mavlink import StreamError, read_signing_key, record_duration_s, stream_record
    from harness.sinks.record import RecordError, read_record

    _check_output_file(out, "--out", "run.tlog")
    try:
        table, metadata = read_record(Path(record))
        key = read_signing_key(signing_key) if signing_key is not None else None
    except (RecordError, StreamError) as error:
        fail(str(error))
    start = time.time() - record_duration_s(table, rate_hz)  # real wall clock, never in the future
    with atomic_path(out) as tmp:
        counts = stream_record(table, metadata, None, rate_hz, None, tmp, key, wall_start_s=start)
    typer.echo(f"wrote {out}: {counts['episodes']} episodes, {counts['messages']} messages")


@record_app.command("to-rrd")
def record_to_rrd(
    records: list[str] = typer.Argument(..., help="Run records (steps.parquet); several lie side by side."),
    out: Path = typer.Option(..., "--out", help="The .rrd to write."),
    episodes: int = typer.Option(20, "--episodes", min=1, help="Episodes of each record drawn (the first ones)."),
    spawn: bool = typer.Option(False, "--spawn", help="Open the rerun viewer on it."),
) -> None:
    """A rerun recording of run records (docs/rerun.md)."""
    from harness.sinks.record import RecordError, read_record

    _check_rrd(out)
    runs = {}
    for path in records:
        try:
            table, metadata = read_record(Path(path))
        except RecordError as error:
            fail(str(error))
        name = f"{metadata.get('scenario') or 'run'}/{metadata.get('backend') or 'record'}"
        while name in runs:
            name += "_"
        runs[name] = (table, metadata)
    _write_rrd(out, runs, spawn, episodes)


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
        loaded = _load_scenario(scenario)
    else:
        try:
            loaded = load_scenario(metadata.get("scenario") or "level0")
        except ScenarioError:
            loaded = _load_scenario("level0")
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


def _paper_measure(policy: str, episodes: int, jsbsim_episodes: int):
    """The harness's own figures for paper-check: the shipped policy's success per level and backend
    (seeds 10^6 L), and at level 3 with another laser range."""
    from harness.analysis.metrics import summarise
    from harness.policies.actors import load_policy
    from harness.rollout.runner import run_episodes
    from harness.world.scenario import load_scenario

    def measure(kind: str, options: dict) -> dict:
        if kind == "turn":  # one steady JSBSim turn and the airframe's envelope at that speed
            from harness.airframe.model import turn_envelope
            from harness.analysis.turn_sweep import jsbsim_turn_sweep

            scenario = load_scenario("level0")
            (point,) = jsbsim_turn_sweep(scenario.jsbsim, [options["speed"]], [options["ay"]], home=scenario.home)
            (envelope,) = turn_envelope(scenario.jsbsim.aircraft, [options["speed"]])
            return {**point, "radius_min": envelope["radius_min"]}
        if kind == "laser":
            scenario = load_scenario({"name": "level3", "level": 3, "params": {"laser_range": options["laser_range"]}})
            n, backend, level = episodes, "pointmass", 3
        else:
            level, backend = options["level"], options["backend"]
            scenario = load_scenario(f"level{level}")
            n = episodes if backend == "pointmass" else jsbsim_episodes
        summary = summarise(run_episodes(scenario, load_policy(policy, scenario), n, seed=1_000_000 * level,
                                         backend=backend), 1.0)
        return {"episodes": n, **{f"success@{k}": summary[f"success@{k}"]["rate"] * 100 for k in (1, 5, 10)}}

    return measure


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
    from harness.analysis.paper_check import PaperDataError, check, claims_markdown

    path = Path(folder)
    if not path.is_dir():
        fail(f"{folder}: no such folder (the paper's published data)")
    _matchup(_load_scenario("level3"), policy, {}, None, None)  # a bad policy fails before any work
    try:
        result = check(path, _paper_measure(policy, episodes, jsbsim_episodes))
    except PaperDataError as error:
        fail(str(error))
    typer.echo(json.dumps(result, indent=2, allow_nan=False) if as_json else claims_markdown(result).rstrip())


@app.command("sweep")
def sweep_cmd(
    scenario: str = typer.Argument(..., help="Scenario file or the name of a shipped one."),
    policy: str = typer.Option(..., "--policy", help="'scripted' or a policy folder."),
    vary: str = typer.Option(..., "--vary", metavar="KEY=V1,V2,...",
                             help="A dotted scenario key and its values, e.g. jsbsim.wind.east_mps=0,3,6,9, "
                                  "params.laser_noise_m=0,10,20 or params.command_delay_steps=0,1,2."),
    backend: str = typer.Option("pointmass", "--backend"),
    episodes: int = typer.Option(100, "--episodes", min=1, help="Episodes per value (the same seeds)."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0),
    out: Optional[str] = typer.Option(None, "--out", help="Folder for sweep.json and sweep.png."),
    workers: Optional[int] = typer.Option(None, "--workers",
                                          help="Processes for the episodes of every value (default: the cores; "
                                               "the results do not depend on it)."),
    as_json: bool = typer.Option(False, "--json", help="Print sweep.json to stdout."),
) -> None:
    """Success@1/5/10 with Wilson intervals at each value of one scenario key."""
    from harness.analysis.sweep import parse_vary, plot_sweep, sweep, varied
    from harness.rollout.parallel import default_workers
    from harness.world.scenario import ScenarioError

    check_backend(backend)
    check_workers(workers)
    try:
        key, values = parse_vary(vary)
    except ValueError as error:
        fail(str(error))
    base = _load_scenario(scenario)
    check_episodes(episodes * len(values))
    try:
        for value in values:
            varied(base, key, value)
    except ScenarioError as error:
        fail(f"--vary {key}: {str(error).removeprefix('<dict>: ')}")
    _matchup(base, policy, {}, None, None)  # a bad policy fails before any flies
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
    as_json: bool = typer.Option(False, "--json", help="Print the points as a JSON list."),
) -> None:
    """Hold constant turn commands and compare the fitted radius with V^2/a_y."""
    from harness.analysis.turn_sweep import pointmass_turn_sweep
    from harness.world.scenario import resolve_params

    check_backend(backend)
    speed_values, ay_values = _floats(speeds, "--speeds", 1.0, 200.0), _floats(ay, "--ay", 0.01, 100.0)
    loaded = _load_scenario(scenario)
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


@scenario_app.command("check")
def scenario_check(files: list[str] = typer.Argument(..., help="Scenario files to validate.")) -> None:
    """Validate scenario files and build what an evaluation would (initial geometry, the JSBSim
    airframe); one line per file, exit 2 if any is bad."""
    from harness.airframe.model import AircraftError
    from harness.world.rules import check_buildable
    from harness.world.scenario import ScenarioError, load_scenario, resolve_params

    bad = 0
    for name in files:
        try:
            loaded = load_scenario(name)
            check_buildable(loaded)
        except (ScenarioError, AircraftError) as error:
            where = "" if str(error).startswith(str(name)) else f"{name}: "
            typer.echo(f"harness: error: {where}{error}", err=True)
            bad += 1
            continue
        params = resolve_params(loaded)
        typer.echo(f"{name}: ok (preset {loaded.preset}, level {loaded.level}, K {loaded.capture_steps}, "
                   f"a_y_max {params.ay_max:g} m/s^2, R_min {params.turn_radius_min:.0f} m, "
                   f"r_cap {params.capture_radius:g} m)")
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


@bench_app.command("world")
def bench_world_cmd(
    scenario: str = typer.Option("level3", "--scenario", help="Scenario to step (default: level 3, 4 obstacles)."),
    batches: str = typer.Option("1,64,256,1024", "--batches"),
    seconds: float = typer.Option(1.0, "--seconds", min=0.05, help="Minimum time per batch size."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Point-mass world env-steps/s on one core at several batch sizes."""
    from harness.bench import bench_world, one_core

    loaded = _load_scenario(scenario)
    batch_sizes = _floats(batches, "--batches")
    if any(b < 1 or b != int(b) or b > 100_000 for b in batch_sizes):
        fail(f"--batches: expected whole numbers from 1 to 100000, got {batches!r}")
    with one_core() as core:
        rows = bench_world(loaded, [int(b) for b in batch_sizes], min_seconds=seconds)
    report = {"benchmark": "world", "scenario": loaded.name, "core": core, "results": rows}
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"world ({loaded.name}, random actions, one core)")
    for row in rows:
        typer.echo(f"  batch {row['batch']:5d}: {row['env_steps_per_s']:10.0f} env-steps/s "
                   f"(mean episode {row['mean_episode_steps']:.0f} steps)")


@bench_app.command("record")
def bench_record_cmd(
    scenario: str = typer.Option("level3", "--scenario", help="Scenario flown by the scripted pursuers."),
    episodes: int = typer.Option(500, "--episodes", min=1, max=100_000, help="Episodes per round."),
    rounds: int = typer.Option(5, "--rounds", min=1, max=100),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """What --record costs: evaluate's point-mass loop with and without the run record, one core."""
    from harness.bench import bench_record, one_core

    loaded = _load_scenario(scenario)
    with one_core() as core:
        report = {"core": core, **bench_record(loaded, episodes, rounds)}
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"record ({report['scenario']}, {episodes} episodes x {rounds} rounds, one core): "
               f"{report['episodes_per_s']:.1f} episodes/s plain, {report['recorded_episodes_per_s']:.1f} recorded; "
               f"recording_overhead {report['recording_overhead'] * 100:.1f} %")


@bench_app.command("jsbsim")
def bench_jsbsim_cmd(
    scenario: str = typer.Option("level1", "--scenario", help="Scenario flown by the scripted pursuers."),
    envs: int = typer.Option(48, "--envs", min=1,
                             help="Environments per batch (3 aircraft each; 48: evaluate's batch on jsbsim)."),
    seconds: float = typer.Option(3.0, "--seconds", min=0.2, help="Minimum time for the backend run."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """JSBSim backend aircraft-steps/s (autopilot, world, metrics) against bare run() of the airframe."""
    from harness.bench import bench_jsbsim, one_core

    loaded = _load_scenario(scenario)
    with one_core() as core:
        report = {"benchmark": "jsbsim", "core": core, **_fly(bench_jsbsim, loaded, envs, seconds)}
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"jsbsim ({report['scenario']}, {report['rate_hz']} Hz, {report['episodes']} episodes, one core)")
    typer.echo(f"  backend:  {report['aircraft_steps_per_s']:10.0f} aircraft-steps/s (autopilot, world, metrics)")
    typer.echo(f"  bare run: {report['bare_run_steps_per_s']:10.0f} steps/s (same airframe, no autopilot)")
    typer.echo(f"  engaged:  {report['engaged_run_steps_per_s']:10.0f} steps/s (run() alone, autopilot engaged: "
               f"{report['engaged_ratio_vs_bare_run']:.2f} of bare)")
    typer.echo(f"  ratio_vs_bare_run {report['ratio_vs_bare_run']:.2f}")
    split = report["time_split"]
    typer.echo("  time split: " + ", ".join(f"{name} {share * 100:.0f} %" for name, share in split.items()))


@bench_app.command("validate")
def bench_validate_cmd(
    policy: str = typer.Option("policies/maddpg-cl", "--policy", help="'scripted' or a policy folder."),
    episodes: int = typer.Option(200, "--episodes", min=1, help="Episodes per level (the protocol has 1000)."),
    seed: int = typer.Option(1_000_000, "--seed", min=0, help="Base seed of every level."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """The paper's protocol (levels 0-3) on JSBSim with 1 and 2 workers: episodes/s, speed-up, projected time."""
    from harness.bench import bench_validate

    _matchup(_load_scenario("level0"), policy, {}, None, None)  # a bad --policy fails before any flying
    with _progress(episodes * 4 * 2, "bench validate") as bar:
        report = {"benchmark": "validate", **_fly(bench_validate, policy, episodes, seed, progress=bar.update)}
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"paper protocol on JSBSim ({report['policy']}, levels 0-3, {episodes} episodes each, "
               f"{report['cores']} cores)")
    for row in report["runs"]:
        rates = ", ".join(f"L{r['level']} {r['success@10'] * 100:.0f} %" for r in row["levels"])
        typer.echo(f"  {row['workers']} worker(s): {row['episodes_per_s']:6.2f} episodes/s; 4 x 1000 episodes in "
                   f"{row['projected_protocol_s'] / 60:5.1f} min (success@10 {rates})")
    if "speedup_2_vs_1" in report:
        typer.echo(f"  speedup_2_vs_1 {report['speedup_2_vs_1']:.2f}")


@bench_app.command("learner")
def bench_learner_cmd(
    seconds: float = typer.Option(4.0, "--seconds", min=0.2, help="Time per learner (split in two rounds)."),
    threads: int = typer.Option(2, "--threads", min=1),
    independent: bool = typer.Option(False, "--independent-actors", help="Three pursuer actors, not one shared."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """MADDPG updates/s: the batched learner against a plain per-agent implementation, in one run."""
    from harness.bench import bench_learner

    report = bench_learner(seconds, threads=threads, shared_pursuer_actor=not independent)
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"learner (batch {report['batch_size']}, {threads} threads): batched {report['updates_per_s']:.1f} "
               f"updates/s, naive {report['naive_updates_per_s']:.1f} updates/s, "
               f"speedup_vs_naive {report['speedup_vs_naive']:.2f}")


@app.command()
def train(
    out: Path = typer.Option(..., "--out", help="Run folder (checkpoints, logs, plots, exported policies)."),
    resume: bool = typer.Option(False, "--resume", help="Continue the run in --out from its last checkpoint."),
    seed: int = typer.Option(0, "--seed", min=0),
    minutes: float = typer.Option(95.0, "--minutes", min=0.1,
                                  help="Wall-clock budget of the training: the warm start and the training loop, "
                                       "resumes included (the warm start's rounds run whole). The final "
                                       "evaluation (--final-eval-episodes per level for each exported policy) "
                                       "comes after it."),
    max_env_steps: int = typer.Option(50_000_000, "--max-env-steps", min=1,
                                      help="Step budget: with a generous --minutes, a run is reproducible bitwise."),
    preset: str = typer.Option("paper-data", "--preset"),
    n_envs: int = typer.Option(64, "--n-envs", min=1),
    updates_per_env_step: float = typer.Option(0.125, "--updates-per-env-step", min=0.0),
    imitation_episodes: int = typer.Option(1000, "--imitation-episodes", min=0,
                                           help="Scripted demonstrations per level for the warm start; 0: none."),
    target_imitation: bool = typer.Option(True, "--target-imitation/--no-target-imitation",
                                          help="Warm-start the target's actor on the scripted evader too "
                                               "(--no-target-imitation: it starts untrained, as in the paper)."),
    reward_forms: Optional[str] = typer.Option(None, "--reward-forms",
                                     help="paper: section 3.3's reward forms; shaped: the project's earlier ones "
                                          "(the shipped policies'); default paper."),
    target_kinematics: Optional[str] = typer.Option(None, "--target-kinematics",
                                          help="paper: eq. 4's per-axis acceleration limit for the target; "
                                               "norm-clip: the vector's length (the shipped policies'); "
                                               "default paper."),
    promotion: Optional[str] = typer.Option(
        None, "--promotion", help="Curriculum promotion rule: project (min episodes and steps per level; default) "
                                  "or paper (Algorithm 1: 2 x window episodes, 2 x buffer run steps)."),
    target_contact_cost: Optional[float] = typer.Option(
        None, "--target-contact-cost", min=0.0, metavar="COST",
        help="The target's penalty for a UAV within r_safe while training (the paper's single collision "
             "term: target_mu_c = 5, cheaper than a held capture; a departure named in the card)."),
    freeze_target_after: Optional[int] = typer.Option(
        None, "--freeze-target-after", min=0, metavar="EPISODES",
        help="Stop training the target's actor once the run has this many episodes: the pursuers end with "
             "a best response to a fixed target (a departure named in the card; allowed with --resume)."),
    anchor_weight: float = typer.Option(0.5, "--anchor-weight", min=0.0,
                                        help="Pursuers' pull towards the scripted teacher's actions on replayed "
                                             "states (0: plain MADDPG actor loss)."),
    target_anchor_weight: float = typer.Option(0.0, "--target-anchor-weight", min=0.0,
                                               help="The same pull for the target (0: its own reward alone)."),
    noise_start: float = typer.Option(0.2, "--noise-start", min=0.0),
    shared_actor: bool = typer.Option(True, "--shared-actor/--independent-actors"),
    actor_hidden: str = typer.Option("128,128", "--actor-hidden",
                                     help="Actor hidden layer sizes, comma-separated (Table 2: 128,128; "
                                          "the critics keep 128,128)."),
    target_actor_hidden: Optional[str] = typer.Option(
        None, "--target-actor-hidden", metavar="SIZES",
        help="The target's actor hidden layers when narrower than --actor-hidden, e.g. 128,128 (Table 2) "
             "beside pursuers of 256,256 (default: the same as the pursuers')."),
    actor_features: Optional[str] = typer.Option(
        None, "--actor-features", metavar="NAME",
        help="Fixed input features appended to the pursuers' observation (a departure from the paper's "
             "actor, named in the card): teammates-heading-frame."),
    teacher: list[str] = typer.Option([], "--teacher", metavar="KEY=VALUE",
                                      help="A scripted teacher setting (repeatable), e.g. chase_speed=29; the "
                                           "keys are ScriptedPursuers' tunables, 'none' switches an optional one off."),
    eval_every: Optional[int] = typer.Option(
        None, "--eval-every", min=0, metavar="EPISODES",
        help="Greedy evaluation on every level each EPISODES training episodes (default 2000; 0: none); "
             "the best in the last level becomes maddpg-cl. Training itself is unchanged (allowed with --resume)."),
    last_level_eval_every: Optional[int] = typer.Option(
        None, "--last-level-eval-every", min=0, metavar="EPISODES",
        help="The evaluation interval once in the last level, where maddpg-cl is chosen (default: --eval-every; "
             "allowed with --resume)."),
    eval_episodes: Optional[int] = typer.Option(
        None, "--eval-episodes", min=1, metavar="N",
        help="Episodes per level in each periodic evaluation (default 200; allowed with --resume)."),
    final_eval_episodes: int = typer.Option(1000, "--final-eval-episodes", min=0),
    export: Optional[Path] = typer.Option(None, "--export", help="Copy the final policies here (e.g. policies/)."),
    workers: Optional[int] = typer.Option(None, "--workers",
                                          help="Processes for the evaluations' episodes (default: the cores; "
                                               "evaluations smaller than a shard stay in one; figures do not "
                                               "depend on it)."),
) -> None:
    """Train MADDPG with the curriculum; checkpoints every few minutes, --resume after an interrupt."""
    import shlex

    from harness.train.curriculum import CurriculumConfig
    from harness.train.maddpg import MADDPGConfig, check_target_actor_hidden
    from harness.train.trainer import TrainConfig, Trainer, finish_run

    if preset not in ("paper-data", "paper-table"):
        fail(f"--preset: unknown preset {preset!r}")
    check_workers(workers)
    from typing import get_args

    from harness.world.scenario import RewardForms, TargetKinematics

    if promotion not in (None, "project", "paper"):
        fail(f"--promotion: unknown rule {promotion!r}; available: project, paper")
    if reward_forms not in (None, *get_args(RewardForms)):
        fail(f"--reward-forms: unknown forms {reward_forms!r}; available: {', '.join(get_args(RewardForms))}")
    if target_kinematics not in (None, *get_args(TargetKinematics)):
        fail(f"--target-kinematics: unknown kinematics {target_kinematics!r}; available: "
             f"{', '.join(get_args(TargetKinematics))}")
    actor_layers = _layer_sizes(actor_hidden)
    if not actor_layers or min(actor_layers) < 1:
        fail(f"--actor-hidden: expected positive layer sizes separated by commas, got {actor_hidden!r}")
    actor_sizes = None if actor_layers == MADDPGConfig.hidden else actor_layers  # None: same as the critics'
    target_sizes = None
    if target_actor_hidden is not None:
        target_sizes = _layer_sizes(target_actor_hidden)
        try:
            check_target_actor_hidden(target_sizes, actor_layers)
        except ValueError as error:
            fail(f"--target-actor-hidden {target_actor_hidden!r} (with --actor-hidden {actor_hidden}): {error}")
        if target_sizes == actor_layers:
            target_sizes = None  # the same layers: the default arithmetic
    teacher_settings = parse_teacher_settings(teacher)
    from harness.policies.features import feature_count

    try:
        feature_count(actor_features)
    except ValueError as error:
        fail(f"--actor-features: {error}")
    command = "harness " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    resumes: list[str] = []
    if resume:
        if teacher:
            fail("--teacher: a resumed run keeps the teacher recorded in its config.json")
        if not target_imitation:
            fail("--no-target-imitation: a resumed run keeps the warm start recorded in its config.json")
        if actor_features is not None:
            fail("--actor-features: a resumed run keeps the actors recorded in its config.json")
        if target_actor_hidden is not None:
            fail("--target-actor-hidden: a resumed run keeps the actors recorded in its config.json")
        if target_contact_cost is not None:
            fail("--target-contact-cost: a resumed run keeps the rewards recorded in its config.json")
        if reward_forms is not None or target_kinematics is not None or promotion is not None:
            fail("--reward-forms/--target-kinematics/--promotion: a resumed run keeps the rules recorded in its "
                 "config.json")
        config_path = out / "config.json"
        if not config_path.is_file():
            fail(f"{out}: no run to resume (config.json missing)")
        try:
            saved = json.loads(config_path.read_text())
            config = TrainConfig.from_dict(saved["config"])
            resumes = [*saved.get("resumes", []), command]
            command = saved["command"]
        except KeyError as error:
            fail(f"{config_path}: cannot resume: field {error} missing")
        except (ValueError, TypeError) as error:  # JSONDecodeError is a ValueError
            fail(f"{config_path}: cannot resume: {error}")
        config.max_minutes = minutes
        config.max_env_steps = max_env_steps if max_env_steps != 50_000_000 else config.max_env_steps
        if freeze_target_after is not None:
            config.target_frozen_after_episodes = freeze_target_after
    else:
        from harness.atomic import current_folder

        if current_folder(out / "checkpoint") is not None:
            fail(f"{out}: holds a run already; pass --resume or choose another --out")
        config = TrainConfig(preset=preset, seed=seed, n_envs=n_envs, max_minutes=minutes, max_env_steps=max_env_steps,
                             updates_per_env_step=updates_per_env_step, imitation_episodes=imitation_episodes,
                             target_imitation=target_imitation, target_contact_cost=target_contact_cost,
                             reward_forms=reward_forms or "paper", target_kinematics=target_kinematics or "paper",
                             target_frozen_after_episodes=freeze_target_after,
                             final_eval_episodes=final_eval_episodes, teacher=teacher_settings,
                             maddpg=MADDPGConfig(noise_start=noise_start, anchor_weight=anchor_weight,
                                                 target_anchor_weight=target_anchor_weight,
                                                 shared_pursuer_actor=shared_actor,
                                                 actor_hidden=actor_sizes, target_actor_hidden=target_sizes,
                                                 actor_features=actor_features))
        if promotion is not None:
            config.curriculum = CurriculumConfig(rule=promotion, buffer_size=config.maddpg.buffer_size)
    # Periodic evaluations fly fresh seeds on exported copies of the actors and draw nothing from the
    # training RNGs, so their schedule changes which snapshot is kept, never the training itself.
    if eval_every is not None:
        config.eval_every_episodes = eval_every
    if last_level_eval_every is not None:
        config.last_level_eval_every_episodes = last_level_eval_every
    if eval_episodes is not None:
        config.eval_episodes = eval_episodes
    try:
        from harness.rollout.parallel import default_workers

        trainer = Trainer(config, out, command=command, resume=resume, log=lambda m: tqdm_write(m),
                          resumes=resumes, workers=default_workers() if workers is None else workers)
    except (FileExistsError, FileNotFoundError) as error:
        fail(str(error))
    from tqdm import tqdm

    with tqdm(total=int(config.max_minutes * 60), desc="training", unit="s", file=sys.stderr,
              dynamic_ncols=True, initial=int(trainer.wall_before), mininterval=2.0) as bar:
        def progress(status: dict) -> None:
            seconds = min(int(status["wall_s"]), bar.total)
            if seconds > bar.n:
                bar.set_postfix(level=status["level"], episodes=status["episodes"],
                                success=f"{status['success_rate'] * 100:.0f}%", refresh=False)
                bar.update(seconds - bar.n)  # tqdm redraws at most every mininterval

        try:
            trainer.run(progress)
        except KeyboardInterrupt:
            trainer.save_checkpoint()
            typer.echo(f"interrupted; checkpoint saved. Continue with: harness train --out {out} --resume", err=True)
            raise typer.Exit(130) from None
    finish_run(trainer, export=export, log=tqdm_write)


def _layer_sizes(text: str) -> tuple[int, ...]:
    """'256,256' -> (256, 256); () where a part is not an integer (the caller names the option)."""
    try:
        return tuple(int(size) for size in text.split(","))
    except ValueError:
        return ()


def parse_teacher_settings(assignments: list[str], option: str = "--teacher") -> dict:
    """The scripted pursuers' settings with each ``KEY=VALUE`` applied (one-line errors naming ``option``)."""
    from harness.rollout.matchup import MatchupError, parse_scripted_settings

    try:
        return parse_scripted_settings(assignments, option)
    except MatchupError as error:
        fail(str(error))


def tqdm_write(message: str) -> None:
    from tqdm import tqdm

    tqdm.write(message, file=sys.stderr)


@policy_app.command("info")
def policy_info(folder: Path = typer.Argument(..., help="Policy folder.")) -> None:
    """Print a policy's card."""
    from harness.policies.actors import PolicyError, read_card

    try:
        read_card(folder)
    except PolicyError as error:
        fail(str(error))
    typer.echo((folder / "card.yaml").read_text(encoding="utf-8").rstrip())


@policy_app.command("export-onnx")
def policy_export_onnx(
    folder: Path = typer.Argument(..., help="Policy folder."),
    out: Optional[Path] = typer.Option(None, "--out", help="Output folder (default: the policy folder)."),
) -> None:
    """Write each actor of a policy as an ONNX model (input: observation, output: action in [-1, 1])."""
    from harness.policies.actors import PolicyError
    from harness.policies.export import export_onnx

    try:
        written = export_onnx(folder, out or folder)
    except PolicyError as error:
        fail(str(error))
    for path in written:
        typer.echo(f"wrote {path}")


@autopilot_app.command("design")
def autopilot_design(
    aircraft: str = typer.Option("aerosonde-uav", "--aircraft", help="Folder name under aircraft/."),
    speeds: str = typer.Option("20,24,28,32", "--speeds", help="Design grid, m/s (at least two)."),
    as_json: bool = typer.Option(False, "--json", help="Print design.json to stdout as well."),
) -> None:
    """Design every autopilot loop from JSBSim's linearisation; write gains, design.json and a report."""
    from harness.airframe.design import design_aircraft, fly_design
    from harness.airframe.design_report import all_margins_met, design_json, flown_agrees, write_design
    from harness.airframe.model import AircraftError, TrimError
    from harness.paths import data_dir

    grid = _floats(speeds, "--speeds", 5.0, 100.0)
    if len(grid) < 2 or sorted(grid) != grid or len(set(grid)) != len(grid):
        fail("--speeds: give at least two increasing airspeeds")
    folder = data_dir("aircraft") / aircraft
    try:
        design = design_aircraft(aircraft, grid)
    except (AircraftError, TrimError) as error:
        fail(f"--aircraft {aircraft}: {error}")
    command = f"harness autopilot design --aircraft {aircraft} --speeds {','.join(f'{v:g}' for v in grid)}"
    design["flown"] = fly_design(design, command)  # the gains as JSBSim flies them, beside the prediction
    written = write_design(design, folder, command)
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
    aircraft: str = typer.Option("aerosonde-uav", "--aircraft", help="Folder name under aircraft/."),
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

    if record is not None:
        try:
            read_record(Path(record))  # refuse a bad record before the flights
        except RecordError as error:
            fail(f"--record: {error}")
    try:
        data = fit(aircraft)
    except AircraftError as error:
        fail(f"--aircraft {aircraft}: {error}")
    data["command"] = f"harness calibrate --aircraft {aircraft}"
    if record is not None:
        from harness.world.scenario import Scenario, resolve_params

        model = ReducedOrderModel(**data["model"])
        try:
            data["prediction"] = {"record": Path(record).name,
                                  **prediction_errors(Path(record), model, resolve_params(Scenario()))}
        except RecordError as error:
            fail(f"--record: {error}")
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
    aircraft: str = typer.Option("aerosonde-uav", "--aircraft"),
    speeds: str = typer.Option("18,20,24,28,32,35", "--speeds"),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Largest steady level-turn bank, load factor and R_min that trim at each speed."""
    from harness.airframe.model import AircraftError, turn_envelope

    try:
        rows = turn_envelope(aircraft, _floats(speeds, "--speeds", low=1.0, high=200.0))
    except AircraftError as error:
        fail(str(error))
    for row in rows:  # strict JSON: no bank trims at that speed -> no minimum radius
        if not math.isfinite(row["radius_min"]):
            row["radius_min"] = None
    if as_json:
        typer.echo(json.dumps(rows, indent=2))
        return
    typer.echo(f"{'speed':>6} {'max bank':>9} {'n':>6} {'R_min':>8} {'alpha':>7} {'stall margin':>13}")
    for r in rows:
        typer.echo(f"{r['speed']:6.1f} {r['max_bank_deg']:8.0f}° {r['load_factor']:6.2f} {r['radius_min']:7.1f}m "
                   f"{r['alpha_deg']:6.1f}° {r['stall_margin_deg']:12.1f}°")


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # SIGTERM stops a command the way Ctrl-C does: it says what was kept


def main() -> None:
    import signal

    signal.signal(signal.SIGTERM, _terminate)
    app()


if __name__ == "__main__":
    main()
