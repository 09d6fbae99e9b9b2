"""Shards, and validate on worker processes (evaluate's cases: test_runs.py)."""

import json

from typer.testing import CliRunner

from harness.cli import app
from harness.rollout.parallel import shards


def test_shards_cover_the_run_in_order_and_small_runs_stay_in_one_process():
    assert shards(24, 2, "jsbsim") == [(0, 6), (6, 6), (12, 6), (18, 6)]
    assert shards(300, 2, "pointmass") == [(0, 300)]  # not worth a process
    assert shards(24, 1, "jsbsim") == [(0, 24)]
    parts = shards(10_000, 2, "pointmass")
    assert sum(n for _, n in parts) == 10_000 and [s for s, _ in parts] == sorted(s for s, _ in parts)


def test_validate_with_two_workers_writes_what_one_writes(tmp_path, monkeypatch):
    import harness.rollout.parallel

    # Shards small enough that every backend's 8 episodes really spread over the two workers.
    for backend in ("pointmass", "reduced"):
        monkeypatch.setitem(harness.rollout.parallel.MIN_SHARD, backend, 4)
    sharded = {}
    original = harness.rollout.parallel.shards

    def counting(episodes, workers, backend, cluster=False):
        parts = original(episodes, workers, backend, cluster)
        sharded.setdefault((workers, backend), []).append(len(parts))
        return parts

    monkeypatch.setattr(harness.rollout.parallel, "shards", counting)
    outs = {}
    for workers in (1, 2):
        out = tmp_path / f"v{workers}"
        result = CliRunner().invoke(app, ["validate", "level1", "--policy", "scripted", "--episodes", "8", "--seed",
                                          "3", "--no-turn-sweep", "--out", str(out), "--workers", str(workers)])
        assert result.exit_code == 0, result.output
        outs[workers] = out
    before = {}
    for backend in ("pointmass", "jsbsim"):
        one, two = (outs[w] / "level1" / backend for w in (1, 2))
        for name in ("episodes.jsonl", "steps.parquet"):
            assert (one / name).read_bytes() == (two / name).read_bytes(), (backend, name)
            before[backend, name] = (two / name).read_bytes()
    assert all(max(sharded[2, b]) >= 2 for b in ("pointmass", "jsbsim")), sharded  # flown on two workers
    summaries = [json.loads((outs[w] / "summary.json").read_text()) for w in (1, 2)]
    assert summaries[0]["scenarios"][0]["paired"] == summaries[1]["scenarios"][0]["paired"]
    # A finished validation resumed: nothing left to fly, the same files.
    result = CliRunner().invoke(app, ["validate", "level1", "--policy", "scripted", "--episodes", "8", "--seed",
                                      "3", "--no-turn-sweep", "--out", str(outs[2]), "--resume"])
    assert result.exit_code == 0, result.output
    for (backend, name), content in before.items():
        assert (outs[2] / "level1" / backend / name).read_bytes() == content, (backend, name)


def test_sweep_crossplay_and_replay_on_two_workers_give_the_one_process_figures(tmp_path):
    def run(*args):
        result = CliRunner().invoke(app, [*args])
        assert result.exit_code == 0, result.output
        return json.loads(result.stdout)

    def without_wall(report):
        return _drop(report, {"wall_time_s", "episodes_per_s"})

    sweep = ["sweep", "level1", "--policy", "scripted", "--vary", "jsbsim.wind.east_mps=0,4", "--backend", "jsbsim",
             "--episodes", "8", "--seed", "2", "--json"]
    assert run(*sweep, "--workers", "1") == run(*sweep, "--workers", "2")
    cross = ["crossplay", "level1", "--pursuers", "scripted", "--targets", "stationary", "--targets", "evader",
             "--backend", "jsbsim", "--episodes", "8", "--seed", "2", "--json"]
    assert without_wall(run(*cross, "--workers", "1")) == without_wall(run(*cross, "--workers", "2"))
    record = tmp_path / "pm"
    run("evaluate", "level1", "--episodes", "8", "--seed", "2", "--record", "--out", str(record), "--json")
    replay = ["replay", str(record / "steps.parquet"), "--json"]
    assert run(*replay, "--workers", "1") == run(*replay, "--workers", "2")


def _drop(value, keys):
    if isinstance(value, dict):
        return {k: _drop(v, keys) for k, v in value.items() if k not in keys}
    if isinstance(value, list):
        return [_drop(v, keys) for v in value]
    return value


def test_every_shipped_scenario_crosses_to_a_worker_process_with_and_without_overrides():
    """A shard carries its scenario to a spawned worker: every shipped one, and the trainer's levels
    (whose reward overrides are models built at import time), must pickle and resolve the same there."""
    import multiprocessing

    from harness.rollout.runs import RunSpec
    from harness.train.trainer import TrainConfig, level_scenario
    from harness.world.scenario import load_scenario, resolve_params, shipped_scenarios

    scenarios = [load_scenario(name) for name in shipped_scenarios()]
    config = TrainConfig(target_contact_cost=7.0)
    scenarios += [level_scenario(config, level) for level in range(4)]
    assert any(s.params.rewards is not None for s in scenarios)
    specs = [RunSpec(s, "scripted", "pointmass", 0) for s in scenarios]
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        there = pool.map(resolve_params, scenarios)
        returned = pool.map(_spec_scenario, specs)
    assert there == [resolve_params(s) for s in scenarios]
    assert returned == scenarios


def _spec_scenario(spec):
    return spec.scenario
