"""Sim-to-sim validation: both backends on the same episodes, paired, with the report."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from harness.analysis.validate import newcombe_paired_interval, paired_success, parity_verdict, read_episodes, verdicts
from harness.cli import app


def _episodes(successes, salt=0.0):
    # steps tell the episodes apart, as their returns do in real runs
    return [{"seed": i, "steps": 10 + i + salt, "success@10": s} for i, s in enumerate(successes)]


def test_paired_success_counts_and_the_exact_mcnemar_test():
    a = _episodes([True, True, True, False, False, True, True, True])
    b = _episodes([True, False, False, False, True, False, True, False], 0.5)
    p = paired_success(a, b, 10)
    assert (p["a"], p["b"], p["n"], p["deterministic"]) == ("pointmass", "jsbsim", 8, False)
    assert (p["both"], p["a_only"], p["b_only"], p["neither"]) == (2, 4, 1, 1)
    assert (p["both"], p["pointmass_only"], p["jsbsim_only"], p["neither"]) == (2, 4, 1, 1)
    named = paired_success(a, b, 10, names=("reduced", "jsbsim"))
    assert (named["a"], named["b"]) == ("reduced", "jsbsim") and "pointmass_only" not in named
    assert p["difference"] == pytest.approx((1 - 4) / 8)
    assert p["mcnemar_p"] == pytest.approx(0.375)  # two-sided binomial, 1 of 5 discordant
    assert p["ci_low"] < p["difference"] < p["ci_high"]
    assert p["parity"] == "inconclusive"
    with pytest.raises(ValueError, match="same seeds"):
        paired_success(a, b[::-1], 10)


def test_copies_of_one_episode_are_one_episode_and_get_no_interval():
    copies = [{"seed": i, "steps": 23, "success@10": True} for i in range(20)]
    other = [{"seed": i, "steps": 40, "success@10": False} for i in range(20)]
    p = paired_success(copies, other, 10)
    assert p["deterministic"] and p["n"] == 1 and p["difference"] == -1.0
    assert p["ci_low"] is None and p["mcnemar_p"] is None and p["parity"] is None
    entry = {"scenario": "s", "paired": {f"success@{k}": paired_success(copies, other, k) if k == 10 else p
                                         for k in (1, 5, 10)}}
    rows = verdicts([entry])
    assert [r["verdict"] for r in rows] == ["deterministic"] * 3 and all(r["holds"] is None for r in rows)


def test_newcombe_interval_matches_its_definition_and_covers():
    # Hand computation of method 10 for a = 5, b = 3, c = 1, d = 1 (n = 10).
    low, high = newcombe_paired_interval(5, 3, 1, 1)
    from harness.analysis.metrics import wilson_interval

    l1, u1 = wilson_interval(8, 10)
    l2, u2 = wilson_interval(6, 10)
    phi = 0.0  # AD - BC = 2 lies within n/2 = 5: Newcombe's correction takes it as 0
    assert low == pytest.approx(0.2 - ((0.8 - l1) ** 2 - 2 * phi * (0.8 - l1) * (u2 - 0.6) + (u2 - 0.6) ** 2) ** 0.5)
    assert high == pytest.approx(0.2 + ((u1 - 0.8) ** 2 - 2 * phi * (u1 - 0.8) * (0.6 - l2) + (0.6 - l2) ** 2) ** 0.5)
    assert newcombe_paired_interval(0, 0, 0, 30)[0] > -0.2 and newcombe_paired_interval(0, 0, 0, 30)[1] < 0.2
    # and beyond n/2 it is AD - BC - n/2 (a = 40, b = 5, c = 2, d = 13: 514 of 60 / 2)
    l1, u1 = wilson_interval(45, 60)
    l2, u2 = wilson_interval(42, 60)
    phi = (40 * 13 - 5 * 2 - 30) / (45 * 15 * 42 * 18) ** 0.5
    assert newcombe_paired_interval(40, 5, 2, 13)[0] == pytest.approx(
        0.05 - ((0.75 - l1) ** 2 - 2 * phi * (0.75 - l1) * (u2 - 0.7) + (u2 - 0.7) ** 2) ** 0.5)
    # Six concordant pairs are not parity: the interval keeps a width (it had none before the correction).
    low, high = newcombe_paired_interval(3, 0, 0, 3)
    assert high - low > 0.3 and parity_verdict(low, high) == "inconclusive"
    assert -1.0 <= newcombe_paired_interval(0, 30, 0, 0)[0] and newcombe_paired_interval(0, 30, 0, 0)[1] <= 1.0
    # Coverage near 95 % at n = 40 for correlated outcomes (Wald's falls well below it there).
    rng = np.random.default_rng(0)
    cells = rng.multinomial(40, [0.6, 0.15, 0.05, 0.2], size=2000)  # both, b only, a only, neither
    truth = 0.15 - 0.05
    covered = np.mean([lo <= truth <= hi for lo, hi in (newcombe_paired_interval(*c) for c in cells)])
    assert 0.93 <= covered <= 0.975, covered


def test_parity_is_an_equivalence_claim():
    assert parity_verdict(-0.03, 0.04) == "holds"
    assert parity_verdict(-0.08, 0.02) == "inconclusive"  # McNemar would say "no difference"
    assert parity_verdict(0.06, 0.2) == "fails" and parity_verdict(-0.3, -0.051) == "fails"
    wide = paired_success(_episodes([True, False] * 5), _episodes([False, True] * 5, 0.5), 10)
    assert wide["mcnemar_p"] >= 0.05 and wide["parity"] == "inconclusive"


def test_validate_writes_both_backends_and_its_figures_equal_evaluate(tmp_path):
    out = tmp_path / "val"
    result = CliRunner().invoke(app, ["validate", "level1", "--policy", "scripted", "--episodes", "4", "--seed", "9",
                                      "--out", str(out), "--no-turn-sweep"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert {"policy", "episodes", "seed", "scenarios", "verdicts"} <= set(summary)
    (entry,) = summary["scenarios"]
    for backend in ("pointmass", "jsbsim"):
        folder = out / "level1" / backend
        assert {p.name for p in folder.iterdir()} == {"run.json", "episodes.jsonl", "summary.json", "steps.parquet"}
        plain = CliRunner().invoke(app, ["evaluate", "level1", "--policy", "scripted", "--episodes", "4", "--seed", "9",
                                         "--backend", backend, "--json"])
        expected = json.loads(plain.stdout)
        for k in (1, 5, 10):
            assert entry["backends"][backend][f"success@{k}"] == expected[f"success@{k}"]
        assert entry["backends"][backend]["failure_causes"] == expected["failure_causes"]
    episodes = {b: [json.loads(line) for line in (out / "level1" / b / "episodes.jsonl").read_text().splitlines()]
                for b in ("pointmass", "jsbsim")}
    for k in (1, 5, 10):
        assert entry["paired"][f"success@{k}"] == paired_success(episodes["pointmass"], episodes["jsbsim"], k)
    tracking = entry["tracking"]
    assert tracking["steps"] > 0 and tracking["stall_margin_deg"]["min"] > 0.0
    assert {v["check"].split(":")[0] for v in summary["verdicts"]} == {"level1"}
    parity = [v for v in summary["verdicts"] if "success parity" in v["check"]]
    assert [v["check"].split("(")[1].split(",")[0] for v in parity] == ["success@1", "success@5", "success@10"] * (
        1 + ("paired_reduced" in entry))
    for v, k in zip(parity, (1, 5, 10)):
        assert v["verdict"] == entry["paired"][f"success@{k}"]["parity"]
        assert v["holds"] == {"holds": True, "fails": False}.get(v["verdict"])
    assert entry["backends"]["pointmass"]["distinct_episodes"] == 4
    assert "### Failure causes" in (out / "report.md").read_text() and "### How it flies" in (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and "<table>" in html
    assert {p.name for p in (out / "figures").iterdir()} == {"success.png", "failures.png", "tracking.png",
                                                            "open_loop_level1.png", "arena_level1.png", "budget.png"}
    # The loss budget: every backend of the chain flew the same episodes, each step is its pair's paired
    # difference, and the steps add up to JSBSim minus the point mass.
    from harness.analysis.validate import BUDGET_CHAIN, backends_for
    from harness.world.scenario import load_scenario

    budget = summary["budget"]["level1"]
    assert budget == entry["budget"] and budget["chain"] == list(BUDGET_CHAIN)
    assert list(entry["backends"]) == list(backends_for(load_scenario("level1")))
    flown = {b: read_episodes(out / "level1" / b) for b in budget["chain"]}
    for step in budget["steps"]:
        assert step["success@10"] == paired_success(flown[step["from"]], flown[step["to"]], 10,
                                                    names=(step["from"], step["to"]))
    seeds = [e["seed"] for e in flown["pointmass"]]
    assert all([e["seed"] for e in episodes_of] == seeds for episodes_of in flown.values())  # the same episodes
    total = budget["total"]["success@10"]
    assert (total["a"], total["b"]) == ("pointmass", "jsbsim")
    assert total["difference"] == entry["paired"]["success@10"]["difference"]
    assert "## Loss budget" in (out / "report.md").read_text()
    # a_y tracking per backend: the point mass flies its commands exactly, JSBSim's is the tracking's own
    assert set(entry["ay_tracking"]) == set(budget["chain"])
    assert entry["ay_tracking"]["pointmass"]["rms_error"] < 1e-6 and entry["ay_tracking"]["pointmass"]["best_lag_steps"] == 0
    assert entry["ay_tracking"]["jsbsim"] == tracking["ay"]
    # Obstacle clearance from the record and the redrawn geometry: no episode that did not end on an
    # obstacle came within r_safe (10 m) of one, and the style's figures are those clearances'.
    import pandas as pd

    from harness.analysis.validate import obstacle_clearances
    from harness.world.scenario import load_scenario

    frame = pd.read_parquet(out / "level1" / "jsbsim" / "steps.parquet")
    least = obstacle_clearances(load_scenario("level1"), episodes["jsbsim"], frame[frame["vehicle"] != "target"])
    assert len(least) == 4 and all(gap >= 10.0 for gap, e in zip(least, episodes["jsbsim"])
                                   if e["failure_cause"] != "obstacle")
    assert entry["style"]["jsbsim"]["obstacle_clearance_m"]["median"] == pytest.approx(float(np.median(least)))
    assert set(entry["style"]) == set(entry["backends"])
    open_loop = entry["open_loop"]
    assert open_loop["backend"] == "jsbsim" and open_loop["episodes"] == 4
    assert "Open loop" in (out / "report.md").read_text()
    # An airframe with no steady turn at a speed (below its level-trim range): null figures, a dash each.
    from harness.analysis.report import write_report

    summary["envelope"] = [{"speed": 20.0, "max_bank_deg": 0.0, "load_factor": 1.0, "radius_min": None,
                            "stall_margin_deg": None}]
    write_report(summary, out)
    assert "| 20 | 0 | 1.00 | - | - |" in (out / "report.md").read_text()


def test_validate_refuses_bad_input_before_flying(tmp_path):
    for args, needle in ((["no-such-scenario"], "no such file"), (["level1", "level1"], "each scenario once")):
        result = CliRunner().invoke(app, ["validate", *args, "--policy", "scripted", "--out", str(tmp_path / "v")])
        assert result.exit_code == 2 and needle in result.stderr and result.stderr.strip().count("\n") == 0
        assert not (tmp_path / "v").exists()
    result = CliRunner().invoke(app, ["validate", "level1", "--policy", "/no/policy", "--out", str(tmp_path / "v")])
    assert result.exit_code == 2 and "no such policy folder" in result.stderr
    for extra, needle in ((["--paper-data", str(tmp_path / "none")], "--paper-data"),
                          (["--sweep", "jsbsim.nope=1"], "jsbsim.nope: unknown key"),
                          (["--sweep", "jsbsim.wind.east_mps=x"], "valid number")):
        result = CliRunner().invoke(app, ["validate", "level1", "--policy", "scripted", "--out", str(tmp_path / "v"),
                                          *extra])
        assert result.exit_code == 2 and needle in result.stderr and result.stderr.strip().count("\n") == 0, extra
        assert not (tmp_path / "v").exists()


def test_open_loop_replay_is_exact_on_its_own_backend_and_diverges_on_jsbsim(tmp_path):
    from harness.analysis.replay import replay
    from harness.world.scenario import load_scenario

    out = tmp_path / "pm"
    result = CliRunner().invoke(app, ["evaluate", "level2", "--policy", "scripted", "--episodes", "3", "--seed", "5",
                                      "--record", "--out", str(out)])
    assert result.exit_code == 0, result.output
    record = out / "steps.parquet"
    scenario = load_scenario("level2")
    same = replay(record, "pointmass", scenario)
    assert max(same["position_divergence_m"]["p90"]) < 1e-6  # the point mass flies its own commands exactly
    aircraft = replay(record, "jsbsim", scenario)
    assert aircraft["episodes"] == 3 and len(aircraft["time_s"]) == len(same["time_s"])
    median = aircraft["position_divergence_m"]["median"]
    assert median[0] > 0.05 and max(median) > 5.0  # the aircraft's path departs and the gap grows
    folder = tmp_path / "rp"
    cli = CliRunner().invoke(app, ["replay", str(record), "--backend", "jsbsim", "--out", str(folder)])
    assert cli.exit_code == 0, cli.output
    saved = json.loads((folder / "replay.json").read_text())
    assert saved["position_divergence_m"]["median"] == median and (folder / "replay.png").is_file()
    bad = CliRunner().invoke(app, ["replay", str(tmp_path / "none.parquet")])
    assert bad.exit_code == 2 and "none.parquet" in bad.stderr


def test_robustness_options_are_deterministic_batch_independent_and_bite():
    from harness.policies.actors import load_policy
    from harness.rollout.runner import run_episodes
    from harness.world.rules import VecWorld
    from harness.world.scenario import load_scenario

    base = run_episodes(load_scenario("level1"), load_policy("scripted", load_scenario("level1")), 30, seed=5)
    for params in ({"laser_noise_m": 20.0}, {"command_delay_steps": 2}):
        scenario = load_scenario({"name": "level1", "level": 1, "params": params})
        bundle = load_policy("scripted", scenario)
        flown = run_episodes(scenario, bundle, 30, seed=5, batch=7)
        assert flown == run_episodes(scenario, bundle, 30, seed=5, batch=30)  # seeded per episode
        assert flown != base, params
    noisy = VecWorld(load_scenario({"level": 1, "params": {"laser_noise_m": 20.0}}), 2)
    clean = VecWorld(load_scenario({"level": 1}), 2)
    (a, _), (b, _) = noisy.reset(), clean.reset()
    assert (a[..., :10] == b[..., :10]).all() and 5.0 < abs(a[..., 10:] - b[..., 10:]).mean() * 200 < 20.0


def test_sweep_varies_one_key_and_refuses_bad_ones_before_flying(tmp_path):
    out = tmp_path / "sw"
    result = CliRunner().invoke(app, ["sweep", "level1", "--policy", "scripted", "--vary",
                                      "params.command_delay_steps=0,2", "--episodes", "20", "--out", str(out)])
    assert result.exit_code == 0, result.output
    saved = json.loads((out / "sweep.json").read_text())
    assert saved["key"] == "params.command_delay_steps" and saved["values"] == [0, 2]
    plain = json.loads(CliRunner().invoke(app, ["evaluate", "level1", "--episodes", "20", "--json"]).stdout)
    assert saved["results"][0]["success@10"] == plain["success@10"]  # value 0 is the scenario as it is
    assert saved["results"][1]["success@10"]["rate"] < saved["results"][0]["success@10"]["rate"]
    assert (out / "sweep.png").is_file()
    for vary, needle in (("params.no_such=1", "unknown key"), ("jsbsim.wind.east_mps=0,x", "valid number"),
                         ("novalues", "KEY=V1,V2")):
        bad = CliRunner().invoke(app, ["sweep", "level1", "--policy", "scripted", "--vary", vary,
                                       "--out", str(tmp_path / "bad")])
        assert bad.exit_code == 2 and needle in bad.stderr and bad.stderr.strip().count("\n") == 0, vary
        assert not (tmp_path / "bad").exists()


def test_validate_on_a_fixed_start_reports_one_distinct_episode_and_no_parity_verdict(tmp_path):
    out = tmp_path / "ring"
    result = CliRunner().invoke(app, ["validate", "ring-start", "--policy", "scripted", "--episodes", "3",
                                      "--out", str(out), "--no-turn-sweep"])
    assert result.exit_code == 0, result.output
    (entry,) = json.loads((out / "summary.json").read_text())["scenarios"]
    assert {b: s["distinct_episodes"] for b, s in entry["backends"].items()} == {b: 1 for b in entry["backends"]}
    assert all(p["deterministic"] and p["parity"] is None and p["ci_low"] is None for p in entry["paired"].values())
    parity = [v for v in json.loads((out / "summary.json").read_text())["verdicts"] if "parity" in v["check"]]
    assert parity and all(v["verdict"] == "deterministic" and v["holds"] is None for v in parity)


def test_validate_with_two_policies_writes_the_side_by_side_report(tmp_path):
    """Each policy validated on the same episodes in a folder of its own, then together: the success table
    per policy and backend, each one's JSBSim-minus-point-mass pairs, and the second minus the first."""
    out = tmp_path / "both"
    result = CliRunner().invoke(app, ["validate", "level1", "--policy", "scripted", "--policy", "policies/maddpg-cl",
                                      "--episodes", "2", "--seed", "5", "--out", str(out), "--no-turn-sweep",
                                      "--sweep", "params.command_delay_steps=1"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["policies"] == ["scripted", "maddpg-cl"]
    for label in summary["policies"]:
        own = json.loads((out / label / "summary.json").read_text())
        assert own == summary["validations"][label] and own["policy"] == label
        assert summary["parity"]["level1"][label]["success@10"] == own["scenarios"][0]["paired"]["success@10"]
    (row,) = summary["comparison"]["level1"]
    assert (row["a"], row["b"]) == ("scripted", "maddpg-cl")
    assert summary["opponent"]["kind"] in ("own", "stationary")  # the first has no learned target: none imposed
    assert set(summary["budget"]["level1"]) == {"scripted", "maddpg-cl"}
    for backend in ("pointmass", "jsbsim"):
        episodes = [[json.loads(line) for line in (out / label / "level1" / backend / "episodes.jsonl").read_text()
                     .splitlines()] for label in ("scripted", "maddpg-cl")]
        for k in (1, 5, 10):
            assert row[backend][f"success@{k}"] == paired_success(*episodes, k, names=("scripted", "maddpg-cl"))
    (swept,) = summary["sweeps"]
    assert swept["key"] == "params.command_delay_steps" and swept["values"] == [1]
    for label in summary["policies"]:
        assert [r["success@10"] for r in swept["policies"][label]] == \
            [r["success@10"] for r in summary["validations"][label]["sweeps"][0]["results"]]
    report = (out / "report.md").read_text()
    assert "## Success" in report and "maddpg-cl - scripted" in report and "(maddpg-cl/report.html)" in report
    assert "## Robustness: params.command_delay_steps" in report and "## How they fly" in report
    assert summary["style"]["level1"]["maddpg-cl"]["jsbsim"] == summary["validations"]["maddpg-cl"]["scenarios"][0][
        "style"]["jsbsim"]
    assert "level1: JSBSim success@10 maddpg-cl minus scripted" in result.stdout
    refused = CliRunner().invoke(app, ["validate", "level1", "--policy", "scripted", "--policy", "nowhere",
                                       "--episodes", "3", "--out", str(tmp_path / "bad")])
    assert refused.exit_code == 2 and not (tmp_path / "bad").exists()  # the second policy checked before flying


def test_two_learned_policies_are_compared_against_one_opponent(tmp_path):
    """With several policies, every one flies the first one's learned target (each backend's run.json
    names it) and the summary says so; --target-policy own lets each fly its own, --target a behaviour."""
    out = tmp_path / "common"
    result = CliRunner().invoke(app, ["validate", "level2", "--policy", "policies/maddpg-cl", "--policy",
                                      "policies/maddpg-cl-transfer", "--episodes", "2", "--seed", "7", "--out",
                                      str(out), "--no-turn-sweep"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["opponent"]["kind"] == "learned" and summary["opponent"]["name"] == "maddpg-cl"
    donor = str((Path("policies") / "maddpg-cl").resolve())
    for label in ("maddpg-cl", "maddpg-cl-transfer"):
        for backend in ("pointmass", "jsbsim"):
            run = json.loads((out / label / "level2" / backend / "run.json").read_text())
            assert run["target_policy"] == donor, (label, backend)
    from harness.cli.validate import _common_opponent

    pair = ["policies/maddpg-cl", "policies/maddpg-cl-transfer"]
    assert _common_opponent(pair, None, None) == "policies/maddpg-cl"
    assert _common_opponent(pair, None, "own") is None  # each its own co-trained target
    assert _common_opponent(pair, "evader", None) is None  # a scripted target for all
    assert _common_opponent(["policies/maddpg-cl"], None, None) is None  # one policy: its own
