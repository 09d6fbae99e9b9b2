"""Policies brought from elsewhere: ONNX actors (a folder export-onnx writes, a bare .onnx file),
flown by every command that flies, with the safetensors policy's actions and outcomes."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from harness.cli import app
from harness.policies.actors import PolicyError, load_policy
from harness.rollout.runner import run_episodes
from harness.world.scenario import load_scenario

pytest.importorskip("onnxruntime")
SHIPPED = "maddpg-cl"


@pytest.fixture(scope="module")
def onnx_folder(tmp_path_factory) -> Path:
    from harness.paths import data_dir

    out = tmp_path_factory.mktemp("onnx") / "maddpg-cl-onnx"
    result = CliRunner().invoke(app, ["policy", "export-onnx", str(data_dir("policies") / SHIPPED),
                                      "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def test_what_export_onnx_writes_is_a_policy_folder_with_the_same_actions(onnx_folder):
    scenario = load_scenario("level2")
    numpy_bundle, onnx_bundle = load_policy(SHIPPED, scenario), load_policy(onnx_folder, scenario)
    assert onnx_bundle.target is not None and (onnx_folder / "card.yaml").is_file()
    rng = np.random.default_rng(0)
    obs_uav = rng.uniform(-1, 1, (64, 3, 26)).astype(np.float32)
    obs_target = rng.uniform(-1, 1, (64, 23)).astype(np.float32)
    np.testing.assert_allclose(onnx_bundle.pursuers.act(obs_uav), numpy_bundle.pursuers.act(obs_uav), atol=1e-5)
    np.testing.assert_allclose(onnx_bundle.target.act(obs_target), numpy_bundle.target.act(obs_target), atol=1e-5)


def test_a_bare_onnx_file_flies_with_a_scripted_target(onnx_folder, tmp_path):
    out = tmp_path / "run"
    args = ["evaluate", "level1", "--policy", str(onnx_folder / "pursuer.onnx"), "--episodes", "4",
            "--workers", "2", "--out", str(out)]
    refused = CliRunner().invoke(app, args)
    assert refused.exit_code == 2 and "--target evader" in refused.stderr
    flown = CliRunner().invoke(app, [*args, "--target", "evader"])
    assert flown.exit_code == 0, flown.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 4


def test_an_onnx_model_that_does_not_fit_the_observation_is_refused_in_one_line(onnx_folder, tmp_path):
    scenario = load_scenario("level1")
    with pytest.raises(PolicyError, match=r"target.onnx: input 'observation' takes 23 values per row; the "
                                          r"scenario's pursuer observation has 26"):
        load_policy(onnx_folder / "target.onnx", scenario)
    broken = tmp_path / "broken.onnx"
    broken.write_bytes(b"not a model")
    with pytest.raises(PolicyError, match="broken.onnx: not an ONNX model"):
        load_policy(broken, scenario)


def test_an_onnx_model_with_a_fixed_batch_runs_row_by_row_or_is_refused(tmp_path):
    import torch

    scenario = load_scenario("level1")
    model = torch.nn.Sequential(torch.nn.Linear(26, 2), torch.nn.Tanh()).eval()
    for batch in (1, 4):
        path = tmp_path / f"fixed{batch}.onnx"
        torch.onnx.export(model, (torch.zeros(batch, 26),), str(path), input_names=["observation"],
                          output_names=["action"], dynamo=False)
        if batch == 1:
            bundle = load_policy(path, scenario)
            obs = np.random.default_rng(1).uniform(-1, 1, (5, 3, 26)).astype(np.float32)
            with torch.no_grad():
                expected = model(torch.as_tensor(obs.reshape(15, 26))).numpy().reshape(5, 3, 2)
            np.testing.assert_allclose(bundle.pursuers.act(obs), expected, atol=1e-6)
        else:
            with pytest.raises(PolicyError, match="fixed4.onnx: input 'observation' has a fixed batch of 4"):
                load_policy(path, scenario)


def _pursuit_example(tmp_path: Path) -> Path:
    """docs/policies.md's Python policy, written where a user would keep it (outside the project)."""
    doc = (Path(__file__).resolve().parents[1] / "docs" / "policies.md").read_text()
    (code,) = [block for block in re.findall(r"```python\n(.*?)```", doc, re.S) if block.startswith("# pursuit.py")]
    module = tmp_path / "user" / "pursuit.py"
    module.parent.mkdir()
    module.write_text(code)
    return module


def test_the_documented_python_policy_flies_evaluate_validate_and_stream_on_workers(tmp_path, monkeypatch):
    module = _pursuit_example(tmp_path)
    monkeypatch.chdir(module.parent)  # the docs' relative spelling; workers get the absolute path
    spec = "py:./pursuit.py:Pursuit"
    out = tmp_path / "eval"
    result = CliRunner().invoke(app, ["evaluate", "level1", "--policy", spec, "--target", "evader", "--episodes", "6",
                                      "--workers", "2", "--seed", "7", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policy"] == "pure-pursuit" and summary["episodes"] == 6
    one = run_episodes(load_scenario("level1").model_copy(update={"target": load_scenario("level1").target.model_copy(
        update={"behaviour": "evader"})}), load_policy(f"py:{module}:Pursuit", load_scenario("level1")), 6, seed=7)
    flown = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert [r["steps"] for r in flown] == [r["steps"] for r in one]  # two workers: the in-process episodes
    result = CliRunner().invoke(app, ["validate", "level1", "--policy", spec, "--target", "evader", "--episodes", "1",
                                      "--no-turn-sweep", "--workers", "2", "--out", str(tmp_path / "val")])
    assert result.exit_code in (0, 1), result.output
    assert (tmp_path / "val" / "summary.json").is_file()
    tlog = tmp_path / "pursuit.tlog"
    result = CliRunner().invoke(app, ["stream", "level1", "--policy", spec, "--target", "evader", "--episodes", "1",
                                      "--tlog", str(tlog), "--speed", "max"])
    assert result.exit_code == 0, result.output
    assert tlog.stat().st_size > 1000


@pytest.mark.slow  # ~7 s of Ray start-up; the default suite's local workers take the same spec path
def test_the_python_policy_flies_on_a_local_ray_instance(tmp_path):
    pytest.importorskip("ray")
    module = _pursuit_example(tmp_path)
    out = tmp_path / "ray"
    result = CliRunner().invoke(app, ["evaluate", "level1", "--policy", f"py:{module}:Pursuit", "--target", "evader",
                                      "--episodes", "4", "--ray", "local", "--workers", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "summary.json").read_text())["episodes"] == 4


def test_a_python_policy_that_breaks_the_protocol_is_refused_in_one_line(tmp_path):
    scenario = load_scenario("level1")
    bad = tmp_path / "bad.py"
    bad.write_text("import numpy as np\nclass Wrong:\n    def __init__(self, params):\n        pass\n"
                   "    def act(self, obs):\n        return np.zeros((obs.shape[0], 2))\n"
                   "def broken(params):\n    raise RuntimeError('no weights here')\n")
    for spec, needle in ((f"py:{bad}:Wrong", "act returned shape (1, 2); expected (1, 3, 2)"),
                         (f"py:{bad}:broken", "broken(params) raised RuntimeError: no weights here"),
                         (f"py:{bad}:Missing", "has no attribute 'Missing'"),
                         ("py:no_such_module_anywhere:make", "cannot import no_such_module_anywhere"),
                         (f"py:{tmp_path / 'absent.py'}:make", "no such file"),
                         ("py:justonepart", "expected py:MODULE:ATTR")):
        with pytest.raises(PolicyError, match=re.escape(needle)):
            load_policy(spec, scenario)


def test_the_documented_training_loop_writes_a_folder_that_flies(tmp_path, monkeypatch):
    doc = (Path(__file__).resolve().parents[1] / "docs" / "policies.md").read_text()
    (code,) = [block for block in re.findall(r"```python\n(.*?)```", doc, re.S) if "write_policy(" in block]
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "policies.md", "exec"), {})
    result = CliRunner().invoke(app, ["policy", "check", "my-policy"])
    assert result.exit_code == 0 and "uav_0: numpy MLP [26, 64, 2], relu hidden, tanh output" in result.stdout
    result = CliRunner().invoke(app, ["evaluate", "level1", "--policy", "my-policy", "--target", "evader",
                                      "--episodes", "2", "--out", str(tmp_path / "run")])
    assert result.exit_code == 0, result.output


def test_one_policy_as_numpy_onnx_and_a_torch_callable_acts_and_flies_alike():
    """`harness bench policy`'s comparison, small: the three kinds' actions within 1e-5 on the
    observations the run met, and no episode flown differently."""
    result = CliRunner().invoke(app, ["bench", "policy", "--policy", SHIPPED, "--episodes", "6", "--batches", "4",
                                      "--seconds", "0.01", "--json"])
    assert result.exit_code == 0, result.output
    kinds = {row["kind"]: row for row in json.loads(result.stdout)["kinds"]}
    assert set(kinds) == {"numpy", "onnx", "torch"}
    for row in kinds.values():
        assert row["max_action_difference"] < 1e-5 and row["max_target_action_difference"] < 1e-5
        assert row["episodes_differing"] == [] and row["success"] == kinds["numpy"]["success"]


def test_a_python_policy_flies_crossplay_and_sweep(tmp_path):
    module = _pursuit_example(tmp_path)
    spec = f"py:{module}:Pursuit"
    result = CliRunner().invoke(app, ["crossplay", "level1", "--pursuers", spec, "--pursuers", "scripted",
                                      "--targets", "evader", "--episodes", "2", "--workers", "1", "--json"])
    assert result.exit_code == 0, result.output
    assert spec in result.stdout
    result = CliRunner().invoke(app, ["sweep", "level1", "--policy", spec, "--target", "evader", "--vary",
                                      "params.ay_max=5,10", "--episodes", "2", "--workers", "1", "--json"])
    assert result.exit_code == 0, result.output
    assert [row["value"] for row in json.loads(result.stdout)["results"]] == [5, 10]


def test_per_uav_onnx_actors_each_fly_their_own_uav(tmp_path):
    from harness.policies.export import write_policy
    from harness.world.scenario import resolve_params

    scenario = load_scenario("level1")
    rng = np.random.default_rng(3)
    nets = {f"uav_{i}": [(rng.normal(0, 0.3, (8, 26)).astype(np.float32), np.zeros(8, np.float32)),
                         (rng.normal(0, 0.3, (2, 8)).astype(np.float32), np.zeros(2, np.float32))] for i in range(3)}
    folder = write_policy(tmp_path / "three", nets, resolve_params(scenario), name="three")
    result = CliRunner().invoke(app, ["policy", "export-onnx", str(folder), "--out", str(tmp_path / "three-onnx")])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "three-onnx").glob("*.onnx")) == ["uav_0.onnx", "uav_1.onnx", "uav_2.onnx"]
    obs = rng.uniform(-1, 1, (5, 3, 26)).astype(np.float32)
    numpy_actions = load_policy(folder, scenario).pursuers.act(obs)
    onnx_actions = load_policy(tmp_path / "three-onnx", scenario).pursuers.act(obs)
    np.testing.assert_allclose(onnx_actions, numpy_actions, atol=1e-5)
    assert not np.allclose(numpy_actions[:, 0], numpy_actions[:, 1])  # each UAV its own network
