"""Shards, and validate on worker processes (evaluate's cases: test_runs.py)."""

import json

from typer.testing import CliRunner

from harness.cli import app
from harness.parallel import shards


def test_shards_cover_the_run_in_order_and_small_runs_stay_in_one_process():
    assert shards(24, 2, "jsbsim") == [(0, 8), (8, 8), (16, 8)]
    assert shards(300, 2, "pointmass") == [(0, 300)]  # not worth a process
    assert shards(24, 1, "jsbsim") == [(0, 24)]
    parts = shards(10_000, 2, "pointmass")
    assert sum(n for _, n in parts) == 10_000 and [s for s, _ in parts] == sorted(s for s, _ in parts)


def test_validate_with_two_workers_writes_what_one_writes(tmp_path):
    outs = {}
    for workers in (1, 2):
        out = tmp_path / f"v{workers}"
        result = CliRunner().invoke(app, ["validate", "level1", "--policy", "scripted", "--episodes", "16", "--seed",
                                          "3", "--no-turn-sweep", "--out", str(out), "--workers", str(workers)])
        assert result.exit_code == 0, result.output
        outs[workers] = out
    before = {}
    for backend in ("pointmass", "jsbsim"):
        one, two = (outs[w] / "level1" / backend for w in (1, 2))
        for name in ("episodes.jsonl", "steps.parquet"):
            assert (one / name).read_bytes() == (two / name).read_bytes(), (backend, name)
            before[backend, name] = (two / name).read_bytes()
    summaries = [json.loads((outs[w] / "summary.json").read_text()) for w in (1, 2)]
    assert summaries[0]["scenarios"][0]["paired"] == summaries[1]["scenarios"][0]["paired"]
    # A finished validation resumed: nothing left to fly, the same files.
    result = CliRunner().invoke(app, ["validate", "level1", "--policy", "scripted", "--episodes", "16", "--seed",
                                      "3", "--no-turn-sweep", "--out", str(outs[2]), "--resume"])
    assert result.exit_code == 0, result.output
    for (backend, name), content in before.items():
        assert (outs[2] / "level1" / backend / name).read_bytes() == content, (backend, name)
