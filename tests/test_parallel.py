"""Episodes spread over worker processes give the files one process writes."""

import json
import os

import pyarrow.parquet as pq
from typer.testing import CliRunner

from harness.cli import app
from harness.parallel import shards


def test_shards_cover_the_run_in_order_and_small_runs_stay_in_one_process():
    assert shards(24, 2, "jsbsim") == [(0, 8), (8, 8), (16, 8)]
    assert shards(300, 2, "pointmass") == [(0, 300)]  # not worth a process
    assert shards(24, 1, "jsbsim") == [(0, 24)]
    parts = shards(10_000, 2, "pointmass")
    assert sum(n for _, n in parts) == 10_000 and [s for s, _ in parts] == sorted(s for s, _ in parts)


def test_two_workers_write_what_one_writes_and_the_parent_keeps_its_environment(tmp_path):
    before = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    outs = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        result = CliRunner().invoke(app, ["evaluate", "level2", "--policy", "policies/maddpg-cl", "--backend", "jsbsim",
                                          "--episodes", "24", "--seed", "5", "--record", "--out", str(out),
                                          "--workers", str(workers)])
        assert result.exit_code == 0, result.output
        outs[workers] = out
    assert (outs[1] / "episodes.jsonl").read_bytes() == (outs[2] / "episodes.jsonl").read_bytes()
    one, two = (pq.read_table(outs[w] / "steps.parquet") for w in (1, 2))
    assert one.equals(two) and one.schema.metadata == two.schema.metadata
    summaries = [json.loads((outs[w] / "summary.json").read_text()) for w in (1, 2)]
    for key in ("success@1", "success@5", "success@10", "failure_causes", "mean_steps"):
        assert summaries[0][key] == summaries[1][key]
    assert {k: os.environ.get(k) for k in before} == before


def test_validate_with_two_workers_writes_what_one_writes(tmp_path):
    outs = {}
    for workers in (1, 2):
        out = tmp_path / f"v{workers}"
        result = CliRunner().invoke(app, ["validate", "level1", "--policy", "scripted", "--episodes", "16", "--seed",
                                          "3", "--no-turn-sweep", "--out", str(out), "--workers", str(workers)])
        assert result.exit_code == 0, result.output
        outs[workers] = out
    for backend in ("pointmass", "jsbsim"):
        one, two = (outs[w] / "level1" / backend for w in (1, 2))
        assert (one / "episodes.jsonl").read_bytes() == (two / "episodes.jsonl").read_bytes(), backend
        assert pq.read_table(one / "steps.parquet").equals(pq.read_table(two / "steps.parquet")), backend
    summaries = [json.loads((outs[w] / "summary.json").read_text()) for w in (1, 2)]
    assert summaries[0]["scenarios"][0]["paired"] == summaries[1]["scenarios"][0]["paired"]
