"""What every command shares: the ``harness`` app and its groups, one-line errors, input checks,
progress bars, the run-folder and rerun helpers."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Optional

import typer
import typer.core

# click's Abort (a Ctrl-C at a prompt); typer's vendored click (typer >= 0.24) has none.
_ABORT = getattr((getattr(typer.core, "_click", None) or __import__("click")).exceptions, "Abort", KeyboardInterrupt)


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
        except _ABORT:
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
aircraft_app = typer.Typer(no_args_is_help=True, help="Bring a JSBSim aircraft: make a flyable folder of it.")
app.add_typer(aircraft_app, name="aircraft")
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
MAX_SEED = 2**62 - MAX_EPISODES  # a bound on --seed: seed + episode stays a 64-bit integer (the record's seed column)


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
    from harness.errors import InputError
    from harness.rollout.runs import RunError

    try:
        return run(*args, **kwargs)
    except InputError as error:
        fail(str(error))
    except RunError as error:  # episodes that failed twice: not the input's fault, and not silent
        fail(str(error), code=1)


def _check_buildable(loaded, backend: Optional[str] = None) -> None:
    """What flying would find wrong with the scenario (geometry that cannot be drawn, an airframe
    that will not load, the ideal aircraft's roll authority), found before any output folder is touched."""
    from harness.errors import InputError
    from harness.world.rules import check_buildable

    try:
        check_buildable(loaded, backend=backend)
    except InputError as error:
        fail(str(error))


def _load_scenario(source: str, aircraft: Optional[str] = None):
    """The scenario ``source``, flown by ``aircraft`` when given (``--aircraft NAME|PATH``)."""
    from harness.world.scenario import ScenarioError, load_scenario, with_aircraft

    try:
        scenario = load_scenario(source)
        return scenario if aircraft is None else with_aircraft(scenario, aircraft)
    except ScenarioError as error:
        fail(str(error))


def _check_envelope(loaded, allow: bool) -> list[str]:
    """The scenario's envelope against its airframe's (``harness.airframe.envelope``), before flying:
    one line and exit 2 where the airframe cannot fly it, unless ``allow``; returns what it exceeds."""
    from harness.airframe.envelope import check_envelope
    from harness.errors import InputError

    try:
        return check_envelope(loaded, allow)
    except InputError as error:
        fail(str(error))


POLICY_HELP = ("'scripted', a policy folder (safetensors or ONNX actors), a .onnx file (the pursuers' shared "
               "actor) or py:MODULE:ATTR (a Python policy): docs/policies.md.")
ALLOW_ENVELOPE_HELP = ("Fly even where the airframe cannot fly the scenario's envelope (no level trim at V_min or "
                       "V_max, a_y_max beyond its steady bank); recorded in the run's summary.")


AIRCRAFT_HELP = ("The JSBSim airframe: a shipped name (aerosonde-uav) or a path to an aircraft folder (one "
                 "`harness aircraft prepare` wrote); default: the scenario's jsbsim.aircraft.")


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


def _layer_sizes(text: str) -> tuple[int, ...]:
    """'256,256' -> (256, 256); () where a part is not an integer (the caller names the option)."""
    try:
        return tuple(int(size) for size in text.split(","))
    except ValueError:
        return ()


def parse_teacher_settings(assignments: list[str], option: str = "--teacher", base: Optional[dict] = None) -> dict:
    """The scripted pursuers' settings (``base``, default theirs) with each ``KEY=VALUE`` applied
    (one-line errors naming ``option``)."""
    from harness.rollout.matchup import MatchupError, parse_scripted_settings

    try:
        return parse_scripted_settings(assignments, option, base)
    except MatchupError as error:
        fail(str(error))


def tqdm_write(message: str) -> None:
    from tqdm import tqdm

    tqdm.write(message, file=sys.stderr)
