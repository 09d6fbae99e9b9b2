"""Sim-to-sim validation: both backends on the same episodes, paired, with the report."""

import json

import pytest
from typer.testing import CliRunner

from harness.cli import app
from harness.validate import paired_success


def test_paired_success_counts_and_the_exact_mcnemar_test():
    a = [{"seed": i, "success@10": s} for i, s in enumerate([True, True, True, False, False, True, True, True])]
    b = [{"seed": i, "success@10": s} for i, s in enumerate([True, False, False, False, True, False, True, False])]
    p = paired_success(a, b, 10)
    assert (p["both"], p["pointmass_only"], p["jsbsim_only"], p["neither"]) == (2, 4, 1, 1)
    assert p["difference"] == pytest.approx((1 - 4) / 8)
    assert p["mcnemar_p"] == pytest.approx(0.375)  # two-sided binomial, 1 of 5 discordant
    assert p["ci_low"] < p["difference"] < p["ci_high"]
    with pytest.raises(ValueError, match="same seeds"):
        paired_success(a, b[::-1], 10)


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
        assert {p.name for p in folder.iterdir()} == {"episodes.jsonl", "summary.json", "steps.parquet"}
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
    assert all(v["holds"] in (True, False, None) for v in summary["verdicts"])
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and "<table>" in html
    assert {p.name for p in (out / "figures").iterdir()} == {"success.png", "failures.png", "tracking.png"}


def test_validate_refuses_bad_input_before_flying(tmp_path):
    for args, needle in ((["no-such-scenario"], "no such file"), (["level1", "level1"], "each scenario once")):
        result = CliRunner().invoke(app, ["validate", *args, "--policy", "scripted", "--out", str(tmp_path / "v")])
        assert result.exit_code == 2 and needle in result.stderr and result.stderr.strip().count("\n") == 0
        assert not (tmp_path / "v").exists()
    result = CliRunner().invoke(app, ["validate", "level1", "--policy", "/no/policy", "--out", str(tmp_path / "v")])
    assert result.exit_code == 2 and "no such policy folder" in result.stderr
