import json
import os
import subprocess

import pytest
from conftest import HARNESS
from typer.testing import CliRunner

from harness.cli import app

runner = CliRunner()


def run(*args):
    result = runner.invoke(app, list(args))
    return result


def test_evaluate_writes_episodes_and_summary(tmp_path):
    out = tmp_path / "run"
    result = run("evaluate", "level0", "--policy", "scripted", "--backend", "pointmass", "--episodes", "12",
                 "--seed", "7", "--out", str(out), "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert json.loads((out / "summary.json").read_text()) == summary
    for k in (1, 5, 10):
        entry = summary[f"success@{k}"]
        assert set(entry) == {"rate", "ci_low", "ci_high", "n"} and entry["n"] == 12
        assert entry["ci_low"] <= entry["rate"] <= entry["ci_high"]
    assert set(summary["failure_causes"]) == {"obstacle", "wall", "teammate", "target", "timeout", "upset"}
    assert summary["episodes_per_s"] == pytest.approx(12 / summary["wall_time_s"])
    assert summary["target_kinematics"] == "paper" and summary["reward_forms"] == "paper"
    lines = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert [line["seed"] for line in lines] == list(range(7, 19))
    for line in lines:
        assert {"seed", "outcome", "failure_cause", "steps", "longest_capture_run",
                "success@1", "success@5", "success@10"} <= set(line)
        assert line["success@10"] <= line["success@5"] <= line["success@1"]
        assert (line["outcome"] == "success") == (line["failure_cause"] is None)
        assert line["target_mean_speed"] == 0.0  # level 0: the target cannot move
    assert summary["mean_target_speed"] == 0.0
    rate = sum(line["success@10"] for line in lines) / 12
    assert summary["success@10"]["rate"] == pytest.approx(rate)


def test_scripted_baseline_succeeds_at_level0_and_fails_on_paper_table():
    ok = json.loads(run("evaluate", "level0", "--episodes", "40", "--json").stdout)
    table = json.loads(run("evaluate", "level0-table", "--episodes", "40", "--json").stdout)
    assert ok["success@10"]["rate"] >= 0.9  # R_min 40 m fits inside r_cap 120 m
    assert table["success@10"]["rate"] <= 0.2  # R_min 160 m does not


@pytest.mark.parametrize("args, needle", [
    (["evaluate", "no-such-scenario"], "no such file"),
    (["evaluate", "level0", "--backend", "warp"], "--backend"),
    (["evaluate", "level0", "--policy", "/nonexistent/policy"], "no such policy folder"),
    (["turn-sweep", "--speeds", "20,x"], "--speeds"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, args, needle):
    out = tmp_path / "out"
    result = run(*args, "--out", str(out)) if args[0] == "evaluate" else run(*args)
    assert result.exit_code == 2
    assert needle in result.stderr and result.stderr.strip().count("\n") == 0
    assert not out.exists()


def test_turn_sweep_json_keys_and_accuracy():
    result = run("turn-sweep", "--backend", "pointmass", "--speeds", "20,25,32", "--ay", "2.5,10", "--json")
    assert result.exit_code == 0
    rows = json.loads(result.stdout)
    assert len(rows) == 6
    for row in rows:
        assert {"speed", "ay", "radius", "radius_theory"} <= set(row)
        assert abs(row["radius"] / row["radius_theory"] - 1.0) < 0.01


def test_bench_world_json_and_the_process_keeps_its_cpus():
    before = os.sched_getaffinity(0)
    result = run("bench", "world", "--batches", "1,8", "--seconds", "0.05", "--json")
    assert os.sched_getaffinity(0) == before  # the benchmark ran on one core and gave the others back
    assert result.exit_code == 0
    report = json.loads(result.stdout)
    assert [r["batch"] for r in report["results"]] == [1, 8]
    for row in report["results"]:
        assert row["env_steps_per_s"] == pytest.approx(row["env_steps"] / row["seconds"])
        assert 2.0 < row["mean_episode_steps"] < 100.0  # random actions end level-3 episodes early
    assert report["core"] in before
    assert run("bench", "world", "--batches", "0").exit_code == 2


@pytest.mark.skipif(HARNESS is None, reason="the installed harness script is not on PATH")
def test_console_script_entry_point():
    proc = subprocess.run([HARNESS, "scenario", "list"], capture_output=True, text=True)
    assert proc.returncode == 0 and "level3-table" in proc.stdout


def test_target_override_flies_the_scripted_evader_and_refuses_unknown_behaviours():
    summary = json.loads(run("evaluate", "level2", "--episodes", "4", "--target", "evader", "--json").stdout)
    assert summary["target"] == "evader"
    assert 0.0 < summary["mean_target_speed"] <= 10.0 + 1e-9  # it flees, within level 2's speed limit
    result = run("evaluate", "level2", "--episodes", "4", "--target", "teleport")
    assert result.exit_code == 2 and "--target" in result.stderr


def test_target_policy_flies_another_folders_learned_target():
    # level 2: the shipped maddpg-cl target runs (trained from level 2 on); the level0 bundle's target
    # is its warm-start actor. Cross-play swaps only the target: same pursuers, same seeds.
    args = ("evaluate", "level2", "--policy", "scripted", "--episodes", "8", "--seed", "2000000", "--json")
    evader = json.loads(run(*args, "--target", "evader").stdout)
    learned = json.loads(run(*args, "--target-policy", "maddpg-cl").stdout)
    assert learned["target"] == "learned" and learned["target_policy"] == "maddpg-cl"
    assert "target_policy" not in evader
    assert learned["mean_target_speed"] != evader["mean_target_speed"]
    own = json.loads(run("evaluate", "level2", "--policy", "maddpg-cl", "--episodes", "8", "--seed", "2000000",
                         "--json").stdout)
    crossed = json.loads(run("evaluate", "level2", "--policy", "maddpg-cl", "--target-policy", "level0",
                             "--episodes", "8", "--seed", "2000000", "--json").stdout)
    assert crossed["target_policy"] == "level0"
    assert crossed["mean_target_speed"] != own["mean_target_speed"]
    for bad in (["--target-policy", "scripted"], ["--target-policy", "maddpg-cl", "--target", "evader"],
                ["--target-policy", "no/such/folder"]):
        result = run("evaluate", "level2", "--episodes", "2", *bad)
        assert result.exit_code == 2 and "--target-policy" in result.stderr, bad
        assert len(result.stderr.strip().splitlines()) == 1


def test_crossplay_flies_each_pair_as_evaluate_does_and_writes_its_table(tmp_path):
    common = ("--episodes", "6", "--seed", "2000000")
    result = run("crossplay", "level2", "--pursuers", "scripted", "--pursuers", "scripted:orbit_exponent=3",
                 "--pursuers", "maddpg-cl", "--targets", "evader", "--targets", "own", "--targets", "level0",
                 *common, "--out", str(tmp_path), "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert json.loads((tmp_path / "crossplay.json").read_text()) == report
    assert report["pursuers"] == ["scripted", "scripted:orbit_exponent=3", "maddpg-cl"]
    assert report["targets"] == ["evader", "own", "level0"]
    assert report["cells"][0][1] is None and report["success@10"][0][1] is None  # scripted: no own target
    choices = {"evader": ("--target", "evader"), "own": (), "level0": ("--target-policy", "level0")}
    pursuers = {"scripted": ("--policy", "scripted"),
                "scripted:orbit_exponent=3": ("--policy", "scripted", "--scripted", "orbit_exponent=3"),
                "maddpg-cl": ("--policy", "maddpg-cl")}
    for i, row in enumerate(report["pursuers"]):
        for j, column in enumerate(report["targets"]):
            if report["cells"][i][j] is None:
                continue
            alone = json.loads(run("evaluate", "level2", *pursuers[row], *choices[column], *common, "--json").stdout)
            cell = report["cells"][i][j]
            for key in ("success@1", "success@5", "success@10", "failure_causes", "mean_target_speed"):
                assert cell[key] == alone[key], (row, column, key)
    assert report["cells"][0][0]["mean_target_speed"] != report["cells"][0][2]["mean_target_speed"]
    table = (tmp_path / "crossplay.md").read_text().splitlines()
    assert table[0] == "| pursuers \\ target | evader | own | level0 |"
    assert table[2].startswith("| scripted | ") and table[2].split(" | ")[2] == ""
    assert len(table) == 2 + 3 + 2


@pytest.mark.parametrize("args, option", [
    (["--pursuers", "maddpg-cl", "--targets", "teleport"], "--targets"),
    (["--pursuers", "scripted", "--targets", "scripted"], "--targets"),
    (["--pursuers", "scripted:warp=1", "--targets", "evader"], "--pursuers"),
    (["--pursuers", "maddpg-cl:orbit_exponent=3", "--targets", "evader"], "--pursuers"),
    (["--pursuers", "no/such/folder", "--targets", "evader"], "--pursuers"),
    (["--pursuers", "scripted", "--targets", "evader", "--backend", "warp"], "--backend"),
])
def test_crossplay_refuses_bad_choices_before_flying(tmp_path, args, option):
    result = run("crossplay", "level2", *args, "--targets", "own", "--episodes", "2", "--out", str(tmp_path / "x"))
    assert result.exit_code == 2 and option in result.stderr, result.output
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_scripted_settings_change_the_flown_law_and_are_recorded():
    default = json.loads(run("evaluate", "level0", "--episodes", "20", "--json").stdout)
    wide = json.loads(run("evaluate", "level0", "--episodes", "20", "--json",
                          "--scripted", "orbit_radius=150", "--scripted", "orbit_exponent=3").stdout)
    assert default["scripted_settings"]["orbit_radius"] is None  # derived from R_min
    assert wide["scripted_settings"]["orbit_radius"] == 150.0 and wide["scripted_settings"]["orbit_exponent"] == 3.0
    assert default["success@10"]["rate"] >= 0.9
    assert wide["success@10"]["rate"] == 0.0  # an orbit of 150 m lies outside r_cap (120 m)
    for args in (["--scripted", "warp=1"], ["--policy", "maddpg-cl", "--scripted", "turn_time=1"]):
        result = run("evaluate", "level0", "--episodes", "2", *args)
        assert result.exit_code == 2 and "--scripted" in result.stderr, args
        assert len(result.stderr.strip().splitlines()) == 1
