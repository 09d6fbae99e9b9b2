"""Resumable runs: a run's episodes flown in shards, each finished episode kept as it ends.

A run is N episodes of one matchup (:class:`RunSpec`) on one backend. Its episodes are cut into
shards of consecutive indices, flown in this process, on worker processes or as Ray tasks
(``harness.rollout.parallel``); every episode keeps its index and its seed, so the results do not depend on
how the run was cut, where it flew, or how often it was interrupted.

A run with a folder is resumable. While it flies the folder holds::

    run.json             what the run is: command, scenario (and a digest of it), policy, backend,
                         seed, episodes, record. ``--resume`` refuses a folder whose run.json differs.
    episodes.jsonl       one line per finished episode, appended and flushed in the order they end
    steps.parts/*.arrow  with --record: the finished episodes' run-record rows, one Arrow IPC file
                         per flush, each written whole (temporary name, then renamed)

Finished episodes are written at least every :data:`FLUSH_S` seconds and when a shard ends; an
episode's record rows are written before its line in episodes.jsonl, so a line means the episode
is complete. A run killed at any moment loses at most the episodes of the last flush interval;
``--resume`` reads the folder and flies only the episodes without a line. When every episode has
flown, episodes.jsonl is rewritten in episode order and the parts become ``steps.parquet``: the
same bytes as an uninterrupted run's.

A shard that fails (its worker raised or died) is flown once more, only the episodes it had not
finished; a shard that fails again is listed in the run's ``errors``, never dropped silently.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

from harness.errors import InputError
from harness.policies.callable import absolute_spec, is_callable_spec

RUN_SCHEMA = "harness-run/1"
FLUSH_S = 0.5  # finished episodes reach the folder at least this often
PARTS = "steps.parts"
FAULT_VARIABLE = "HARNESS_FAULT"  # testing aid: make a worker fail (see _inject_fault)


class RunError(ValueError):
    """A run folder that cannot be resumed or written; one line naming the option at fault."""


@dataclass
class RunSpec:
    """Everything a worker needs to fly a run's episodes: plain data, so it crosses processes and
    machines (the policy is loaded where it flies, from its specification)."""

    scenario: object  # harness.world.scenario.Scenario
    policy: str  # 'scripted' or a policy folder
    backend: str
    seed: int
    settings: dict = field(default_factory=dict)  # the scripted pursuers' settings
    target: Optional[str] = None
    target_from: Optional[str] = None
    batch: Optional[int] = None  # None: the backend's default (harness.dynamics.default_batch)
    record: bool = False

    def __post_init__(self) -> None:
        # Folders by absolute path: a worker (a Ray node above all) need not share this process's
        # working directory, only the files at the same place.
        for name in ("policy", "target_from"):
            value = getattr(self, name)
            if is_callable_spec(value):
                setattr(self, name, absolute_spec(value))
            elif value not in (None, "scripted") and Path(value).exists():
                setattr(self, name, str(Path(value).resolve()))

    def identity(self, command: str, episodes: int, policy_name: str) -> dict:
        """What run.json says the run is; ``--resume`` compares it field by field."""
        scenario_json = self.scenario.model_dump_json()
        return {"schema": RUN_SCHEMA, "command": command, "scenario": self.scenario.name,
                "scenario_sha256": hashlib.sha256(scenario_json.encode()).hexdigest(),
                "policy": policy_name, "policy_source": self.policy, "backend": self.backend, "seed": self.seed,
                "episodes": episodes, "record": self.record, "target": self.target,
                "target_policy": self.target_from, "scripted_settings": self.settings}


@dataclass
class RunOutcome:
    results: Sequence[dict]  # one per finished episode, in episode order (a journaled run: JournalResults)
    table: object = None  # the merged run record (pyarrow.Table) when recorded without a folder
    errors: list[dict] = field(default_factory=list)  # shards that failed twice: their missing episodes, error
    wall_s: float = 0.0  # set by the caller: the run's wall time
    folder: Optional[Path] = None  # a recorded run's folder: its record is in the parts until finish_folder
    recorded: bool = False  # the run has a record (in ``table``, or in ``folder``'s parts)

    def record_table(self, first: Optional[int] = None):
        """The run record (pyarrow.Table) of the first ``first`` episodes (None: all), or None when
        not recorded. A folder's record is read from its parts: ask for few episodes (a viewer's)."""
        if not self.recorded or not self.results:
            return None
        episodes = [r["episode"] for r in self.results][:first]
        if self.folder is None:
            import pyarrow as pa
            import pyarrow.compute as pc

            if first is None:
                return self.table
            return self.table.filter(pc.is_in(self.table["episode"], pa.array(episodes, pa.int64())))
        return read_parts(self.folder, set(episodes))


# ---- the folder ---------------------------------------------------------------------------------

def read_identity(folder: Path) -> Optional[dict]:
    try:
        return json.loads((Path(folder) / "run.json").read_text())
    except (OSError, ValueError):
        return None


def check_resume(folder: Path, identity: dict, option: str = "--resume") -> None:
    """Refuse to resume ``folder`` unless it holds a run of the same identity (one line, first difference)."""
    found = read_identity(folder)
    if found is None or found.get("schema") != RUN_SCHEMA:
        raise RunError(f"{option}: {folder} holds no run to resume (no readable run.json)")
    if found.get("command") != identity["command"]:
        raise RunError(f"{option}: {folder} holds a '{found.get('command')}' run, not '{identity['command']}'")
    for key, value in identity.items():
        if found.get(key) != value:
            what = "the scenario's settings" if key == "scenario_sha256" else key
            raise RunError(f"{option}: {folder} is a run with another {what} ({found.get(key)!r}, not {value!r}); "
                           f"use a new --out folder or leave out {option}")


def start_folder(folder: Path, identity: dict) -> None:
    """A fresh run: remove what a previous run left (its journal, parts and results), write run.json."""
    import shutil

    from harness.atomic import write_json

    folder = Path(folder)
    for name in ("episodes.jsonl", "steps.parquet", "summary.json"):
        (folder / name).unlink(missing_ok=True)
    shutil.rmtree(folder / PARTS, ignore_errors=True)
    write_json(folder / "run.json", identity)


def _journal_lines(folder: Path) -> Iterator[tuple[str, dict]]:
    """Each whole, valid line of ``folder``'s episodes.jsonl with its result (a torn last line ends it)."""
    try:
        handle = open(Path(folder) / "episodes.jsonl", encoding="utf-8", newline="\n")
    except FileNotFoundError:
        return
    with handle:
        for line in handle:  # line by line: a large run's journal is never held whole
            if not line.endswith("\n"):
                break  # the run was killed while writing this line
            try:
                entry = json.loads(line)
            except ValueError:
                continue
            if isinstance(entry, dict) and isinstance(entry.get("episode"), int):
                yield line, entry


def read_journal(folder: Path) -> dict[int, dict]:
    """The finished episodes in ``folder``'s episodes.jsonl, by index (a torn last line is ignored)."""
    done: dict[int, dict] = {}
    for _, entry in _journal_lines(folder):
        done.setdefault(entry["episode"], entry)
    return done


class JournalResults(Sequence):
    """A journaled run's episode results (a sequence of the runner's result dicts, in episode order)
    held as their episodes.jsonl lines and decoded when read: about a fifth of the dicts' memory,
    so a run's own process stays small whatever its number of episodes. The values are the
    journal's, exactly (JSON keeps every float)."""

    def __init__(self, lines: Sequence[str]) -> None:
        self.lines = list(lines)

    def __len__(self) -> int:
        return len(self.lines)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [json.loads(line) for line in self.lines[index]]
        return json.loads(self.lines[index])

    def __iter__(self) -> Iterator[dict]:
        return map(json.loads, self.lines)


def write_journal(folder: Path, results: Sequence[dict]) -> None:
    """episodes.jsonl with ``results`` in this order, written atomically one line at a time."""
    from harness.atomic import atomic_path

    with atomic_path(Path(folder) / "episodes.jsonl") as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as out:
        if isinstance(results, JournalResults):
            out.writelines(results.lines)  # already journal lines
            return
        for result in results:
            out.write(jsonl([result]))


# The keys every journal line has (harness.rollout.runner's episode result); a line without them is a stub.
RESULT_KEYS = ("episode", "seed", "outcome", "failure_cause", "end_cause", "steps", "longest_capture_run",
               "success@1", "success@5", "success@10", "return_pursuers", "return_target", "target_mean_speed")


def _read_part(path: Path):
    """A journal part (Arrow IPC) or a finished run's steps.parquet as a table; None when it cannot be
    read or is no run record of this harness (a crash mid-write, another program's file)."""
    import pyarrow as pa

    from harness.sinks.record import COLUMN_NAMES, SCHEMA

    try:
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(path)
        else:
            with pa.OSFile(str(path), "rb") as source:  # read, not mapped: the pages leave with the table
                table = pa.ipc.open_file(source).read_all()
        metadata = json.loads((table.schema.metadata or {}).get(b"harness", b"{}"))
    except (OSError, ValueError, pa.ArrowException):
        return None
    if metadata.get("schema") != SCHEMA or tuple(table.column_names) != tuple(COLUMN_NAMES):
        return None
    return table


def repair_for_resume(folder: Path, spec: "RunSpec", episodes: int) -> dict[int, dict]:
    """Before a resume flies anything: keep the journal's whole, valid lines of this run (a complete
    result, its index in range, its seed the run's), and, for a recorded run, only those whose record
    rows a readable part holds; remove unreadable or foreign parts; rewrite the journal with what is
    kept. Whatever is dropped flies again, so the resumed folder ends as an uninterrupted run's:
    a torn last line (a crash mid-write) is never glued to the next one, a stub line or a deleted,
    corrupt or foreign part never blocks the run. Returns the kept episodes by index."""

    folder = Path(folder)
    kept: dict[int, dict] = {}
    for index, entry in read_journal(folder).items():
        if (0 <= index < episodes and all(key in entry for key in RESULT_KEYS)
                and entry["seed"] == spec.seed + index):
            kept[index] = entry
    if spec.record:
        recorded: set[int] = set()
        finished = folder / "steps.parquet"
        for path in [finished] * finished.is_file() + sorted((folder / PARTS).glob("*.arrow")):
            table = _read_part(path)
            if table is None:
                path.unlink(missing_ok=True)  # unreadable or not ours: its episodes fly again
            else:
                recorded |= set(table["episode"].to_pylist())
        kept = {e: r for e, r in kept.items() if e in recorded}
    if (folder / "episodes.jsonl").exists():
        write_journal(folder, [kept[e] for e in sorted(kept)])
    return kept


def jsonl(results: Sequence[dict]) -> str:
    """Episode results as episodes.jsonl lines (strict JSON, one object per line)."""
    return "".join(json.dumps(r, allow_nan=False) + "\n" for r in results)


class Journal:
    """Appends finished episodes to a run folder: record rows first (a whole file), then the lines."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def append(self, results: Sequence[dict], table=None) -> None:
        if not results:
            return
        if table is not None:
            import pyarrow as pa

            from harness.atomic import atomic_path

            first = min(r["episode"] for r in results)
            path = self.folder / PARTS / f"{first:09d}-{os.getpid()}-{time.monotonic_ns()}.arrow"
            with atomic_path(path) as tmp:
                with pa.OSFile(str(tmp), "wb") as sink, pa.ipc.new_file(sink, table.schema) as writer:
                    writer.write_table(table)
        text = jsonl(results).encode()
        fd = os.open(self.folder / "episodes.jsonl", os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            os.write(fd, text)  # one write with O_APPEND: lines from several workers never interleave
        finally:
            os.close(fd)


def _part_sources(folder: Path, episodes: set[int]) -> tuple[list[tuple[set[int], Path]], dict, dict[int, str]]:
    """Where each of ``episodes`` is recorded: [(the episodes a source holds for this run, its path)],
    each episode claimed by the first source that has it (a finished run's steps.parquet first, then
    the parts in name order); the last claiming source's metadata; and each episode's obstacles as
    JSON text (a large run's obstacles are held as text, not as Python lists). Reads schemas only."""
    import pyarrow as pa

    sources, claimed, last, fragments = [], set(), {}, {}
    finished = Path(folder) / "steps.parquet"  # a finished run's record, resumed (nothing or little to fly)
    for path in [finished] * finished.is_file() + sorted((Path(folder) / PARTS).glob("*.arrow")):
        try:
            if path.suffix == ".parquet":
                import pyarrow.parquet as pq

                schema = pq.read_schema(path)
            else:
                with pa.OSFile(str(path), "rb") as source:
                    schema = pa.ipc.open_file(source).schema
            metadata = json.loads((schema.metadata or {}).get(b"harness", b"{}"))
        except (OSError, ValueError, pa.ArrowException):
            continue  # unreadable: its episodes have no line either, and fly again
        present = {int(e) for e in metadata.get("obstacles", {})}  # a recorder's metadata: every episode it holds
        mine = (present & episodes) - claimed
        if mine:
            claimed |= mine
            sources.append((mine, path))
            every = metadata["obstacles"]
            fragments.update({e: json.dumps(every[str(e)], allow_nan=False) for e in mine})
            metadata["obstacles"] = None  # the key keeps its place in the merged metadata
            last = metadata
    missing = episodes - claimed
    if missing:
        raise RunError(f"{folder}: record rows of episode {min(missing)} missing from {PARTS}/")
    return sources, last, fragments


_OBSTACLES = "\u0000obstacles\u0000"  # stands for the obstacles while the metadata is dumped


def _metadata_json(last: dict, fragments: dict[int, str], policy: Optional[str] = None) -> bytes:
    """The merged record's metadata as JSON: ``json.dumps`` of ``harness.sinks.record.merge_metadata``
    (with ``policy`` set), written from the obstacles' text without rebuilding them as lists."""
    metadata = dict(last)
    if policy is not None:
        metadata["policy"] = policy
    metadata["obstacles"] = _OBSTACLES
    obstacles = "{" + ", ".join(f'"{e}": {fragments[e]}' for e in sorted(fragments)) + "}"
    return json.dumps(metadata, allow_nan=False).replace(json.dumps(_OBSTACLES), obstacles, 1).encode()


def _source_rows(path: Path, mine: set[int]):
    """The rows of episodes ``mine`` from one source, in its order."""
    import pyarrow as pa
    import pyarrow.compute as pc

    table = _read_part(path)
    if table is None:
        raise RunError(f"{path}: unreadable run-record part; fly the run again with --resume")
    present = set(pc.unique(table["episode"]).to_pylist())
    if not mine <= present:
        raise RunError(f"{path}: record rows of episode {min(mine - present)} missing")
    if mine != present:
        table = table.filter(pc.is_in(table["episode"], pa.array(sorted(mine), pa.int64())))
    return table.replace_schema_metadata(None)


def read_parts(folder: Path, episodes: set[int]):
    """The run record of ``episodes`` from the folder's parts, in memory: each episode once, rows in
    order (for a few episodes; :func:`merge_parts` writes a whole run at flat memory)."""
    from harness.sinks.record import in_episode_order

    sources, last, fragments = _part_sources(folder, episodes)
    merged = in_episode_order([_source_rows(path, mine) for mine, path in sources]).combine_chunks()
    return merged.replace_schema_metadata({b"harness": _metadata_json(last, fragments)})


MERGE_EPISODES = 256  # episodes per row group of a merged record: its memory, whatever the run's size


def merge_parts(folder: Path, episodes: set[int], path: Path, policy: Optional[str] = None) -> None:
    """Write the run record of ``episodes`` from the folder's parts to ``path`` (Parquet, atomically),
    one row group per ``MERGE_EPISODES`` episodes in episode order, holding one row group at a time:
    the file a single recorder's table would give, at a memory independent of the run's size."""
    import pyarrow.parquet as pq

    from harness.atomic import atomic_path
    from harness.sinks.record import in_episode_order, record_schema

    sources, last, fragments = _part_sources(folder, episodes)
    schema = record_schema().with_metadata({b"harness": _metadata_json(last, fragments, policy)})
    order, columns = sorted(episodes), schema.remove_metadata()
    with atomic_path(Path(path)) as tmp:
        # Dictionary pages only for the two label columns: for floats they cost 3x the write time.
        with pq.ParquetWriter(tmp, schema, use_dictionary=["vehicle", "event"], write_statistics=False) as writer:
            for start in range(0, len(order), MERGE_EPISODES):
                block = set(order[start:start + MERGE_EPISODES])
                rows = in_episode_order([_source_rows(source, mine & block) for mine, source in sources
                                         if mine & block])
                writer.write_table(rows.cast(columns))  # the writer keeps the schema's metadata


# ---- a shard, wherever it flies -----------------------------------------------------------------

def _inject_fault(episode_ids: Sequence[int], attempt: int, worker: bool) -> None:
    """Testing aid: ``HARNESS_FAULT=raise@E`` makes the shard holding episode E raise when E ends,
    on its first attempt; ``raise@E:always`` on every attempt; ``exit@E`` kills its worker process
    instead (a worker process only; in the run's own process it raises)."""
    spec = os.environ.get(FAULT_VARIABLE)
    if not spec:
        return
    kind, _, rest = spec.partition("@")
    episode, _, when = rest.partition(":")
    if int(episode) in episode_ids and (attempt == 0 or when == "always"):
        if kind == "exit" and worker:
            os._exit(70)
        raise RuntimeError(f"injected fault at episode {episode} (attempt {attempt + 1})")


def fly_shard(job: dict, progress: Optional[Callable[[int], None]] = None) -> dict:
    """Fly ``job['episodes']`` of ``job['spec']``; journal them to ``job['folder']`` as they end, or
    return them (results and record table) when there is no folder."""
    from harness.rollout.matchup import build_matchup
    from harness.rollout.runner import run_episodes
    from harness.sinks.record import StepRecorder

    spec: RunSpec = job["spec"]
    ids = list(job["episodes"])
    matchup = build_matchup(spec.scenario, spec.policy, spec.settings, spec.target, spec.target_from)
    recorder = StepRecorder() if spec.record else None
    journal = Journal(job["folder"]) if job.get("folder") else None
    pending: list[dict] = []
    last = [time.monotonic()]
    parent = os.getppid()

    def flush() -> None:
        if journal is None or not pending:
            return
        table = recorder.take([r["episode"] for r in pending]) if recorder is not None else None
        journal.append(pending, table)
        if progress is not None:
            progress(len(pending))
        pending.clear()
        last[0] = time.monotonic()

    def on_results(results: list[dict]) -> None:
        _inject_fault([r["episode"] for r in results], job.get("attempt", 0), bool(job.get("worker")))
        if journal is None:
            return  # returned whole at the end
        pending.extend(results)
        if job.get("worker") and os.getppid() != parent:
            os._exit(1)  # the run's process is gone: stop rather than write into a folder it no longer owns
        if time.monotonic() - last[0] >= FLUSH_S:
            flush()

    from harness.dynamics import default_batch

    results = run_episodes(matchup.scenario, matchup.bundle, len(ids), seed=spec.seed, backend=spec.backend,
                           batch=spec.batch or default_batch(spec.backend),
                           hooks=[recorder] if recorder is not None else [], episode_ids=ids,
                           on_results=on_results, progress=None if journal is not None else progress)
    flush()
    if journal is not None:
        return {"flown": len(results)}
    return {"flown": len(results), "results": results, "table": recorder.table() if recorder is not None else None}


# ---- a whole run ----------------------------------------------------------------------------------

@dataclass
class RunRequest:
    """One run of :func:`fly_runs`: ``episodes`` of ``spec``, journaled to ``folder`` if given
    (``resume`` continues it; ``identity`` is what run.json says)."""

    spec: RunSpec
    episodes: int
    folder: Optional[Path] = None
    resume: bool = False
    identity: Optional[dict] = None


def fly_run(spec: RunSpec, episodes: int, folder: Optional[Path] = None, workers: int = 1,
            ray: Optional[str] = None, resume: bool = False, identity: Optional[dict] = None,
            progress: Optional[Callable[[int], None]] = None) -> RunOutcome:
    """Fly episodes 0..episodes-1 of ``spec``: in this process (``workers`` 1), on worker processes,
    or as Ray tasks (``ray``: an address, 'auto' or 'local'). With ``folder`` the run is journaled
    there and ``resume`` continues it (``identity``, written to run.json, must then match; check it
    with :func:`check_resume` before calling). Returns every finished episode in order, the merged
    record, and the shards that failed twice."""
    return fly_runs([RunRequest(spec, episodes, folder, resume, identity)], workers, ray, progress)[0]


def fly_runs(requests: Sequence[RunRequest], workers: int = 1, ray: Optional[str] = None,
             progress: Optional[Callable[[int], None]] = None) -> list[RunOutcome]:
    """Several runs' shards through one executor, so that no worker waits for the slowest shard of
    one run before the next run starts (a protocol's levels, validate's backends); as :func:`fly_run`
    for each."""
    from harness.rollout.parallel import execute, shards

    if ray is not None:
        from harness.rollout.parallel import connect_ray

        connect_ray(ray)  # before any folder is touched: an unreachable cluster changes nothing
    states = []
    jobs = []
    for index, request in enumerate(requests):
        folder = Path(request.folder) if request.folder is not None else None
        resumed: dict[int, dict] = {}
        if folder is not None:
            if request.resume:
                (folder / "summary.json").unlink(missing_ok=True)
                resumed = repair_for_resume(folder, request.spec, request.episodes)
            else:
                start_folder(folder, request.identity or {})
        missing = [e for e in range(request.episodes) if e not in resumed]
        if progress is not None and resumed:
            progress(len(resumed))
        states.append({"folder": folder, "returned": {}, "tables": [], "errors": []})
        jobs += [{"spec": request.spec, "episodes": missing[a: a + n], "folder": str(folder) if folder else None,
                  "attempt": 0, "run": index}
                 for a, n in shards(len(missing), workers, request.spec.backend, ray is not None)]

    def remaining(job: dict) -> list[int]:
        folder = states[job["run"]]["folder"]
        if folder is None:
            return list(job["episodes"])
        done = read_journal(folder)
        return [e for e in job["episodes"] if e not in done]

    if jobs:
        for job, outcome in execute(fly_shard, jobs, workers, ray=ray, progress=progress, remaining=remaining,
                                    fatal=(InputError,)):
            state = states[job["run"]]
            if isinstance(outcome, BaseException) or "error" in outcome:
                message = outcome["error"] if isinstance(outcome, dict) else f"{type(outcome).__name__}: {outcome}"
                left = remaining(job)
                if left:
                    state["errors"].append({"episodes": sorted(left), "error": message})
                continue
            if "results" in outcome:  # flown elsewhere (no folder, or a Ray task): gathered here
                if state["folder"] is not None:
                    Journal(state["folder"]).append(outcome["results"], outcome["table"])
                else:
                    state["returned"].update({r["episode"]: r for r in outcome["results"]})
                    if outcome["table"] is not None:
                        state["tables"].append(outcome["table"])
    return [_gather(request, state) for request, state in zip(requests, states)]


def _gather(request: RunRequest, state: dict) -> RunOutcome:
    """A run's finished episodes in order and its merged record; its journal rewritten in order."""
    folder = state["folder"]
    if folder is not None:
        lines: dict[int, str] = {}
        for line, entry in _journal_lines(folder):
            if 0 <= entry["episode"] < request.episodes:
                lines.setdefault(entry["episode"], line)
        results = JournalResults([lines[e] for e in sorted(lines)])
        del lines
    else:
        done = state["returned"]
        results = [done[e] for e in sorted(done)]
    table = None
    if request.spec.record and results and folder is None:
        from harness.sinks.record import merge_tables

        table = merge_tables(state["tables"])
    if folder is not None:

        # Episode order, whatever order they ended in; the journal stays valid for --resume.
        write_journal(folder, results)
    return RunOutcome(results, table, state["errors"], folder=folder, recorded=request.spec.record)


def finish_folder(folder: Path, outcome: RunOutcome, policy_name: str, record: bool = True) -> None:
    """A complete run's record as steps.parquet (merged from the parts at flat memory, the parts then
    removed); an incomplete one keeps its parts. ``record`` False: the parts were for another sink
    (``--rrd``) and no steps.parquet is written."""
    import shutil

    from harness.sinks.record import write_table

    folder = Path(folder)
    if record and outcome.recorded and outcome.results and not outcome.errors:
        if outcome.folder is not None:
            merge_parts(outcome.folder, {r["episode"] for r in outcome.results}, folder / "steps.parquet",
                        policy=policy_name)
        else:
            write_table(outcome.table, folder / "steps.parquet", policy=policy_name)
    else:
        (folder / "steps.parquet").unlink(missing_ok=True)  # a previous run's record is not this run's
    if not outcome.errors:
        shutil.rmtree(folder / PARTS, ignore_errors=True)
