"""The reduced-order backend: a point mass with the aircraft-plus-autopilot response fitted on JSBSim."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from harness.airframe.calibrate import calibrate, second_order_response
from harness.cli import app
from harness.dynamics.reduced import ModelError, ReducedOrderFleet, ReducedOrderModel, model_path
from harness.world.scenario import load_scenario, resolve_params


def test_the_stored_model_is_what_calibration_fits_today():
    """The model file follows the autopilot: refitting on today's JSBSim flights gives the stored tables."""
    stored = json.loads(model_path("aerosonde-uav").read_text())
    fresh = calibrate("aerosonde-uav")
    assert fresh["schema"] == stored["schema"] and fresh["model"]["speeds"] == stored["model"]["speeds"]
    for channel in ("ay", "speed"):
        for key in ("omega", "zeta", "delay_s"):
            np.testing.assert_allclose(fresh["model"][channel][key], stored["model"][channel][key], rtol=1e-4,
                                       atol=1e-6, err_msg=f"{channel}.{key}: rerun `harness calibrate`")
    for row in stored["fit"]:
        assert row["ay_rms"] < 0.2 and row["speed_rms"] < 0.2  # normalised step residuals


def test_the_backend_flies_the_fitted_response():
    """From straight flight, a 10 m/s^2 command: the path's a_y answers as the fitted second-order
    response (the backend and the fit integrate alike), and the steady turn is V^2 / a_y."""
    scenario = load_scenario("level0")
    params = resolve_params(scenario)
    model = ReducedOrderModel.load(model_path("aerosonde-uav"))
    fleet = ReducedOrderFleet(params, 1, model, n_uavs=1)
    pos, vel = np.zeros((1, 1, 2)), np.array([[[20.0, 0.0]]])
    fleet.reset(np.arange(1), pos, vel)
    omega, zeta, delay = (float(v[0]) for v in model.at("ay", np.array([20.0])))
    from harness.dynamics.pointmass import hold_speed_ax

    accel = np.array([[[hold_speed_ax(20.0, 10.0, 0.5), 10.0]]])
    first = []
    for _ in range(80):
        pos, vel = fleet.step(pos, vel, accel, np.ones(1, dtype=bool))
        first.append(fleet.ay[0, 0])
    expected = 10.0 * second_order_response(np.array([0.5, 1.0, 1.5]), omega, zeta, delay, 0.5 / 20)
    np.testing.assert_allclose(first[:3], expected, rtol=0.05)  # the speed moves the tables a little
    assert first[0] < 0.8 * 10.0  # not the point mass's instant turn
    assert first[-1] == pytest.approx(10.0, rel=1e-3)
    result = CliRunner().invoke(app, ["turn-sweep", "--backend", "reduced", "--speeds", "20,32", "--ay", "5,10",
                                      "--json"])
    assert result.exit_code == 0, result.output
    for row in json.loads(result.stdout):
        assert abs(row["radius_error"]) < 0.02, row


def test_evaluate_on_the_reduced_backend_records_its_lag(tmp_path):
    out = tmp_path / "red"
    result = CliRunner().invoke(app, ["evaluate", "level1", "--policy", "scripted", "--episodes", "6", "--seed", "4",
                                      "--backend", "reduced", "--record", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["backend"] == "reduced" and summary["episodes"] == 6
    import pandas as pd

    steps = pd.read_parquet(out / "steps.parquet")
    uavs = steps[(steps["vehicle"] != "target") & steps["ay_cmd"].notna()]
    # The achieved a_y lags the command: its step-to-step changes are smaller than the command's.
    assert (uavs["ay_achieved"] - uavs["ay_cmd"]).abs().mean() > 0.3
    # Underdamped as the flights are (JSBSim's a_y overshoots a 10 m/s^2 step by 13-25 %), within bounds.
    assert 10.0 < uavs["ay_achieved"].abs().max() < 14.0


def test_a_missing_or_foreign_model_file_is_one_line(tmp_path):
    with pytest.raises(ModelError, match="not a readable reduced-order model"):
        ReducedOrderModel.load(tmp_path / "none.json")
    (tmp_path / "other.json").write_text('{"schema": "x"}')
    with pytest.raises(ModelError, match="run `harness calibrate`"):
        ReducedOrderModel.load(tmp_path / "other.json")
    result = CliRunner().invoke(app, ["calibrate", "--record", str(tmp_path / "none.parquet")])
    assert result.exit_code == 2 and "--record" in result.stderr and result.stderr.strip().count("\n") == 0
