"""harness paper-check: the paper's claims against its published data (read where present)."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from harness.analysis.metrics import PAPER_SUCCESS
from harness.analysis.paper_check import check
from harness.cli import app

PAPER_DATA = Path(__file__).resolve().parents[2] / "shared" / "paper-data"
needs_data = pytest.mark.skipif(not (PAPER_DATA / "result.xlsx").is_file(),
                                reason="../shared/paper-data is not beside the checkout")


@needs_data
def test_claims_are_computed_from_the_files():
    claims = {c["claim"].split(" (")[0]: c for c in check(PAPER_DATA)["claims"]}
    assert {"a_y_max", "minimum turn radius", "obstacle radii", "maximum steps per level", "laser range",
            "level 3 success@1 / @5 / @10"} <= set(claims)
    assert "logged turns need up to 10.3" in claims["a_y_max"]["data"]  # not 2.5: the data's run used 10
    assert claims["a_y_max"]["verdict"] == "contradicted by the data"
    assert "45.7-79.2 m" in claims["obstacle radii"]["data"]
    assert claims["laser range"]["verdict"] == "not settled by the data"
    pursuers = next(c for c in check(PAPER_DATA)["claims"] if c["claim"].startswith("pursuers follow"))
    assert pursuers["verdict"] == "consistent with a_y_max 10, not 2.5" and " 0 with a_y_max 10" in pursuers["data"]
    for level in range(4):
        row = claims[f"level {level} success@1 / @5 / @10"]
        assert row["data"] == " / ".join(f"{100 * v:.1f}" for v in PAPER_SUCCESS[level])  # counted from the CSVs
    target = next(c for c in check(PAPER_DATA)["claims"] if c["claim"].startswith("level 3 target"))
    assert "velocity columns say max 14.56" in target["data"]


@needs_data
def test_the_logged_target_follows_the_fitted_update_and_not_the_papers():
    from harness.analysis.paper_check import fit_logged_target, read_paper_data

    _, logs = read_paper_data(PAPER_DATA)
    fitted = fit_logged_target(logs)
    c0, c1 = fitted["coefficients"]
    assert abs(c0 - 1.0) < 0.1 and abs(c1 - 2.0) < 0.1  # least squares lands on the rounded rule
    rule, paper = fitted["rule_residual"], fitted["paper_residual"]
    assert rule["median_m"] < 1e-3 and rule["steps_over_0.1_m"] <= 0.05 * rule["steps"]
    assert paper["rms_m"] > 10 * rule["rms_m"]  # the paper's own update does not describe the log
    claim = next(c for c in check(PAPER_DATA)["claims"] if c["claim"].startswith("the logged target's position"))
    assert claim["verdict"].endswith("p(t+1) = p(t) + (v(t) + 2 v(t+1)) dt")


@needs_data
def test_paper_check_cli_measures_the_shipped_policy_beside_the_paper():
    result = CliRunner().invoke(app, ["paper-check", str(PAPER_DATA), "--episodes", "4", "--jsbsim-episodes", "1",
                                      "--json"])
    assert result.exit_code == 0, result.output
    claims = json.loads(result.stdout)["claims"]
    assert all(set(c) == {"claim", "paper", "data", "harness", "verdict"} for c in claims)
    laser = next(c for c in claims if c["claim"] == "laser range")
    assert "L 150 m" in laser["harness"] and "L 200 m" in laser["harness"]
    success = next(c for c in claims if c["claim"].startswith("level 2 success"))
    assert "pointmass" in success["harness"] and "jsbsim" in success["harness"]
    logged = next(c for c in claims if c["claim"].startswith("the logged target's position"))
    assert "target_kinematics: logged" in logged["harness"]
    assert "level 2: " in logged["harness"] and "level 3: " in logged["harness"]


def test_paper_check_refuses_a_folder_that_is_not_the_data(tmp_path):
    for folder, needle in ((tmp_path / "missing", "no such folder"), (tmp_path, "no result.xlsx")):
        result = CliRunner().invoke(app, ["paper-check", str(folder)])
        assert result.exit_code == 2 and needle in result.stderr and result.stderr.strip().count("\n") == 0
