"""Resumable runs: the files of a run do not depend on how it was cut, where it flew, or how often
it was stopped; failures are retried once and then reported; bad input leaves the folder alone."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from harness.cli import app

RUN = ["evaluate", "level2", "--policy", "policies/maddpg-cl", "--backend", "jsbsim", "--episodes", "16",
       "--seed", "5", "--record"]
FILES = ("episodes.jsonl", "steps.parquet")


def evaluate(out: Path, *extra: str, env: dict | None = None):
    runner = CliRunner(env=env)
    return runner.invoke(app, [*RUN, "--out", str(out), *extra])


def same_files(a: Path, b: Path) -> None:
    for name in FILES:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert not (b / "steps.parts").exists()
    one, two = (json.loads((folder / "summary.json").read_text()) for folder in (a, b))
    wall = {"wall_time_s", "episodes_per_s"}
    assert {k: v for k, v in one.items() if k not in wall} == {k: v for k, v in two.items() if k not in wall}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The run in one process, uninterrupted."""
    out = tmp_path_factory.mktemp("reference") / "run"
    result = evaluate(out, "--workers", "1")
    assert result.exit_code == 0, result.output
    return out


def test_two_workers_write_the_files_one_process_writes(reference, tmp_path):
    before = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    result = evaluate(tmp_path / "two", "--workers", "2")
    assert result.exit_code == 0, result.output
    same_files(reference, tmp_path / "two")
    assert {k: os.environ.get(k) for k in before} == before  # the parent keeps its own environment


def test_ray_local_writes_the_files_one_process_writes(reference, tmp_path):
    pytest.importorskip("ray")
    result = evaluate(tmp_path / "ray", "--ray", "local", "--workers", "2")
    assert result.exit_code == 0, result.output
    same_files(reference, tmp_path / "ray")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_a_run_stopped_part_way_resumes_to_the_uninterrupted_files(reference, tmp_path, signum):
    out = tmp_path / "stopped"
    command = [sys.executable, "-m", "harness.cli", *RUN, "--out", str(out), "--workers", "2"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    journal = out / "episodes.jsonl"
    try:
        deadline = time.monotonic() + 120
        while not (journal.is_file() and journal.read_text().count("\n") >= 1):
            assert process.poll() is None and time.monotonic() < deadline, process.communicate()
            time.sleep(0.02)
        process.send_signal(signum)
        _, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    kept = journal.read_text().count("\n")
    assert 1 <= kept < 16, kept
    assert not (out / "summary.json").exists()  # the folder does not look complete
    if signum == signal.SIGINT:
        assert process.returncode == 130
        assert f"{kept} of 16 episodes kept" in stderr and "--resume" in stderr, stderr
    else:
        time.sleep(0.5)  # the workers die with the run (the kernel kills them): nothing more arrives
        assert journal.read_text().count("\n") == kept
    result = evaluate(out, "--workers", "2", "--resume")
    assert result.exit_code == 0, result.output
    same_files(reference, out)


def test_a_worker_that_raises_is_retried_and_the_files_are_unchanged(reference, tmp_path, monkeypatch):
    monkeypatch.setenv("HARNESS_FAULT", "raise@3")
    result = evaluate(tmp_path / "raised", "--workers", "2")
    assert result.exit_code == 0, result.output
    same_files(reference, tmp_path / "raised")


def test_a_worker_process_that_dies_is_replaced_and_the_files_are_unchanged(reference, tmp_path, monkeypatch):
    monkeypatch.setenv("HARNESS_FAULT", "exit@12")
    result = evaluate(tmp_path / "died", "--workers", "2")
    assert result.exit_code == 0, result.output
    same_files(reference, tmp_path / "died")


def test_a_shard_that_fails_twice_is_reported_and_resume_flies_it(reference, tmp_path, monkeypatch):
    out = tmp_path / "failed"
    monkeypatch.setenv("HARNESS_FAULT", "raise@3:always")
    result = evaluate(out, "--workers", "2")
    assert result.exit_code == 1
    assert "failed twice" in result.stderr and "--resume" in result.stderr, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    missing = [e for error in summary["errors"] for e in error["episodes"]]
    assert 3 in missing and "injected fault at episode 3" in summary["errors"][0]["error"]
    flown = [json.loads(line)["episode"] for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert sorted(flown + missing) == list(range(16)) and flown == sorted(flown)  # each once, none dropped
    assert summary["episodes"] == len(flown) and summary["record"] is None and not (out / "steps.parquet").exists()
    monkeypatch.delenv("HARNESS_FAULT")
    result = evaluate(out, "--workers", "2", "--resume")
    assert result.exit_code == 0, result.output
    same_files(reference, out)


def _snapshot(folder: Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("change, needle", [
    (["--episodes", "12"], "another episodes (16, not 12)"),
    (["--seed", "6"], "another seed"),
    (["--backend", "pointmass"], "another backend"),
])
def test_resume_refuses_another_run_and_overwrites_nothing(reference, change, needle):
    before = _snapshot(reference)
    args = [*RUN, "--out", str(reference), "--resume"]
    for option in change[::2]:
        i = args.index(option)
        args[i + 1] = change[change.index(option) + 1]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2
    message = result.stderr.strip()
    assert message.count("\n") == 0 and message.startswith("harness: error: --resume:") and needle in message, message
    assert _snapshot(reference) == before


def test_resume_refuses_a_folder_of_another_command_or_scenario(reference, tmp_path):
    before = _snapshot(reference)
    for args, needle in (
        (["validate", "level2", "--policy", "policies/maddpg-cl", "--out", str(reference), "--resume"],
         "holds a 'evaluate' run, not 'validate'"),
        ([*RUN[:1], "level1", *RUN[2:], "--out", str(reference), "--resume"], "another scenario ('level2', not 'level1')"),
        ([*RUN, "--out", str(tmp_path), "--resume"], "holds no run to resume"),
    ):
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 2, result.output
        message = result.stderr.strip()
        assert message.count("\n") == 0 and needle in message, message
    assert _snapshot(reference) == before


@pytest.mark.parametrize("args, needle", [
    (["--workers", "0"], "--workers: expected a number of processes from 1 to 256, got 0"),
    (["--ray", "127.0.0.1:9"], "--ray: cannot reach a Ray cluster at '127.0.0.1:9'"),
    (["--ray", "no-port"], "--ray: expected HOST:PORT"),
])
def test_bad_workers_or_cluster_is_one_line_and_overwrites_nothing(reference, args, needle):
    if "--ray" in args:
        pytest.importorskip("ray")
    before = _snapshot(reference)
    result = CliRunner().invoke(app, [*RUN, "--out", str(reference), *args])
    assert result.exit_code == 2, result.output
    message = result.stderr.strip()
    assert message.count("\n") == 0 and needle in message, message
    assert _snapshot(reference) == before


@pytest.mark.slow
def test_a_ray_cluster_started_with_ray_start_gets_the_same_files(reference, tmp_path):
    """The cluster path as the docs give it: `ray start --head`, then --ray HOST:PORT."""
    pytest.importorskip("ray")
    import tempfile

    ray_cli = Path(sys.executable).with_name("ray")
    port = 6390
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    short = tempfile.mkdtemp(prefix="ray-", dir="/tmp")  # Ray's socket paths must stay under 108 characters
    subprocess.run([str(ray_cli), "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
                    f"--temp-dir={short}"], check=True, capture_output=True, env=env, timeout=180)
    try:
        result = evaluate(tmp_path / "cluster", "--ray", f"127.0.0.1:{port}", "--workers", "2")
        assert result.exit_code == 0, result.output
        same_files(reference, tmp_path / "cluster")
    finally:
        subprocess.run([str(ray_cli), "stop", "--force"], capture_output=True, env=env, timeout=120)


def _torn_last_line(folder: Path) -> None:
    text = (folder / "episodes.jsonl").read_text()
    (folder / "episodes.jsonl").write_text(text[: len(text) - len(text.splitlines()[-1]) // 2 - 1])


def _stub_line(folder: Path) -> None:
    lines = (folder / "episodes.jsonl").read_text().splitlines(keepends=True)
    lines[3] = '{"episode": 3}\n'
    (folder / "episodes.jsonl").write_text("".join(lines))


def _corrupt_record(folder: Path) -> None:
    (folder / "steps.parquet").write_bytes(b"PAR1 torn")


def _foreign_record(folder: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"episode": list(range(16))}), folder / "steps.parquet")


def _deleted_record(folder: Path) -> None:
    (folder / "steps.parquet").unlink()


def _torn_part(folder: Path) -> None:
    # A run stopped mid-way: the journal's first lines have a part; the part is then cut short.
    lines = (folder / "episodes.jsonl").read_text().splitlines(keepends=True)
    (folder / "episodes.jsonl").write_text("".join(lines[:5]) + lines[5][:20])
    (folder / "steps.parquet").unlink()
    (folder / "steps.parts").mkdir()
    (folder / "steps.parts" / "000000000-1-1.arrow").write_bytes(b"ARROW1 cut short")
    (folder / "summary.json").unlink()


@pytest.mark.parametrize("damage", [_torn_last_line, _stub_line, _corrupt_record, _foreign_record, _deleted_record,
                                    _torn_part], ids=lambda f: f.__name__.strip("_"))
def test_a_damaged_folder_resumes_to_the_uninterrupted_files(reference, tmp_path, damage):
    """A crash mid-line, a stub line, or a record part that is corrupt, foreign or gone: the resume
    flies again what it cannot trust and ends with the uninterrupted run's files."""
    import shutil

    out = tmp_path / "run"
    shutil.copytree(reference, out)
    damage(out)
    result = evaluate(out, "--workers", "1", "--resume")
    assert result.exit_code == 0, result.output
    same_files(reference, out)


def test_a_journaled_run_returns_the_journal_values_as_compact_lines(tmp_path):
    """A folder run's results are held as journal lines (not dicts) and read back as exactly the
    results an in-memory run returns, in episode order, with a journal rewritten from them."""
    from harness.rollout.runs import JournalResults, RunSpec, fly_run
    from harness.world.scenario import load_scenario

    spec = RunSpec(load_scenario("level1"), "scripted", "pointmass", 7)
    in_memory = fly_run(spec, 6)
    journaled = fly_run(spec, 6, folder=tmp_path / "run", identity=spec.identity("evaluate", 6, "scripted"))
    assert isinstance(journaled.results, JournalResults)
    assert all(isinstance(line, str) for line in journaled.results.lines)
    assert list(journaled.results) == list(in_memory.results)
    assert journaled.results[2] == in_memory.results[2] and journaled.results[1:3] == in_memory.results[1:3]
    lines = (tmp_path / "run" / "episodes.jsonl").read_text().splitlines(keepends=True)
    assert lines == journaled.results.lines and [json.loads(x)["episode"] for x in lines] == list(range(6))
