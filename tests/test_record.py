"""The run record: one row per vehicle per step, written by the episode runner's recorder hook."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from conftest import HARNESS

from harness.policies.actors import load_policy
from harness.rollout.runner import run_episodes
from harness.sinks.record import COLUMN_NAMES, RecordError, StepRecorder, read_record
from harness.world.scenario import load_scenario


def _evaluate(tmp_path: Path, name: str, *extra: str) -> Path:
    out = tmp_path / name
    subprocess.run([HARNESS, "evaluate", "level2", "--policy", "scripted", "--episodes", "12", "--seed", "40",
                    "--out", str(out), *extra], check=True, capture_output=True, text=True)
    return out


def achieved_from_velocities(frame: pd.DataFrame, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(v(t) - v(t-1)) / dt in the trajectory frame of v(t-1), recomputed per vehicle from the columns."""
    frame = frame.sort_values(["episode", "vehicle", "step"])
    prev = frame.groupby(["episode", "vehicle"], observed=True)[["vx", "vy"]].shift(1)
    dvx, dvy = (frame["vx"] - prev["vx"]) / dt, (frame["vy"] - prev["vy"]) / dt
    speed = np.hypot(prev["vx"], prev["vy"])
    tx, ty = prev["vx"] / speed, prev["vy"] / speed
    along, left = dvx * tx + dvy * ty, -dvx * ty + dvy * tx
    return frame.assign(ax_check=along, ay_check=left)


@pytest.mark.skipif(HARNESS is None, reason="the installed harness script is not on PATH")
def test_evaluate_record_writes_every_step_of_every_vehicle(tmp_path):
    recorded = _evaluate(tmp_path, "rec", "--record", "--batch", "5")
    plain = _evaluate(tmp_path, "plain", "--batch", "5")
    assert (recorded / "episodes.jsonl").read_bytes() == (plain / "episodes.jsonl").read_bytes()
    assert not (plain / "steps.parquet").exists()
    episodes = [json.loads(line) for line in (recorded / "episodes.jsonl").read_text().splitlines()]
    frame = pd.read_parquet(recorded / "steps.parquet")
    assert tuple(frame.columns) == COLUMN_NAMES
    assert len(frame) == sum(4 * (e["steps"] + 1) for e in episodes)  # step 0 included
    assert frame.groupby("episode")["step"].max().tolist() == [e["steps"] for e in episodes]
    assert set(frame["vehicle"].astype(str)) == {"uav_0", "uav_1", "uav_2", "target"}
    # The last row of an episode is its final state: its event names what ended it.
    for e in episodes:
        last = frame[(frame["episode"] == e["episode"]) & (frame["step"] == e["steps"])]
        events = set(last["event"].astype(str)) - {""}
        assert events, e
        assert e["end_cause"] in events or (e["end_cause"] == "target" and "target" in events)
        assert (frame[(frame["episode"] == e["episode"]) & (frame["step"] < e["steps"])]["event"] == "").all()
    # The achieved accelerations are the definition, recomputed from the recorded velocities.
    checked = achieved_from_velocities(frame, 0.5).dropna(subset=["ax_check", "ax_achieved"])
    assert len(checked) > 1000
    np.testing.assert_allclose(checked["ax_achieved"], checked["ax_check"], atol=1e-9)
    np.testing.assert_allclose(checked["ay_achieved"], checked["ay_check"], atol=1e-9)
    # The point mass flies its command exactly wherever the speed limits do not bite.
    uavs = frame[frame["vehicle"] != "target"].dropna(subset=["ax_cmd"])
    free = uavs[(uavs["speed"] > 20.0 + 1e-6) & (uavs["speed"] < 32.0 - 1e-6)]
    assert len(free) > 100
    np.testing.assert_allclose(free["ay_achieved"], free["ay_cmd"], atol=1e-9)
    np.testing.assert_allclose(free["ax_achieved"], free["ax_cmd"], atol=1e-9)
    assert uavs["ay_cmd"].abs().max() <= 10.0 and uavs["ax_cmd"].abs().max() <= 2.4
    assert frame["altitude_m"].isna().all() and frame["saturated"].isna().all()  # no attitude on a point mass
    # Start rows have no command; the target's heading is null while it stands still.
    start = frame[frame["step"] == 0]
    assert start["ax_cmd"].isna().all() and start["ay_achieved"].isna().all()
    summary = json.loads((recorded / "summary.json").read_text())
    assert summary["record"] == "steps.parquet"


@pytest.mark.skipif(HARNESS is None, reason="the installed harness script is not on PATH")
def test_the_record_does_not_depend_on_the_batch(tmp_path):
    a = pq.read_table(_evaluate(tmp_path, "b5", "--record", "--batch", "5") / "steps.parquet")
    b = pq.read_table(_evaluate(tmp_path, "b12", "--record", "--batch", "12") / "steps.parquet")
    assert a.equals(b)


def test_jsbsim_rows_carry_the_aircraft_state():
    scenario = load_scenario("level1")
    recorder = StepRecorder()
    episodes = run_episodes(scenario, load_policy("scripted", scenario), 2, seed=7, backend="jsbsim", batch=2,
                            hooks=[recorder])
    table, metadata = recorder.table(), recorder.metadata
    frame = table.to_pandas()
    assert len(frame) == sum(4 * (e["steps"] + 1) for e in episodes)
    assert metadata["backend"] == "jsbsim" and metadata["home"]["altitude_m"] == scenario.home.altitude_m
    uavs, target = frame[frame["vehicle"] != "target"], frame[frame["vehicle"] == "target"]
    for column in ("altitude_m", "airspeed", "bank_deg", "load_factor", "alpha_deg", "stall_margin_deg"):
        assert uavs[column].notna().all(), column
        assert target[column].isna().all(), column
    assert (uavs["altitude_error_m"].abs() < 5.0).all()
    np.testing.assert_allclose(uavs["altitude_error_m"], uavs["altitude_m"] - scenario.home.altitude_m)
    assert (uavs["upset"] == "").all() and target["upset"].isna().all()
    assert uavs["load_factor"].between(0.3, 3.0).all()
    # Turning aircraft bank: where the commanded turn is hard, the bank follows its sign (left = negative).
    hard_left = uavs[uavs["ay_cmd"] > 8.0]
    assert len(hard_left) and (hard_left["bank_deg"] < 0).mean() > 0.8
    checked = achieved_from_velocities(frame, 0.5).dropna(subset=["ax_check", "ax_achieved"])
    np.testing.assert_allclose(checked["ay_achieved"], checked["ay_check"], atol=1e-9)


def test_read_record_refuses_other_files(tmp_path):
    table = pa.table({"x": [1.0]})
    pq.write_table(table, tmp_path / "other.parquet")
    with pytest.raises(RecordError, match="other.parquet: schema None"):
        read_record(tmp_path / "other.parquet")
    (tmp_path / "text.parquet").write_text("not parquet")
    with pytest.raises(RecordError, match="text.parquet: not a readable Parquet"):
        read_record(tmp_path / "text.parquet")


def test_learned_actors_fly_the_same_whatever_the_batch():
    """Actors evaluate each row as its own product, so a learned policy's episodes (and record) do not depend
    on the batch either."""
    scenario = load_scenario("level3")
    bundle = load_policy("policies/maddpg-cl", scenario)
    tables = []
    for batch in (3, 7):
        recorder = StepRecorder()
        run_episodes(scenario, bundle, 7, seed=11, batch=batch, hooks=[recorder])
        tables.append(recorder.table())
    assert tables[0].equals(tables[1])


@pytest.mark.skipif(HARNESS is None, reason="the installed harness script is not on PATH")
def test_evaluate_record_on_jsbsim(tmp_path):
    out = tmp_path / "js"
    subprocess.run([HARNESS, "evaluate", "level0", "--policy", "scripted", "--episodes", "1", "--seed", "3",
                    "--backend", "jsbsim", "--record", "--out", str(out)], check=True, capture_output=True)
    table, metadata = read_record(out / "steps.parquet")
    assert metadata["backend"] == "jsbsim" and metadata["policy"] == "scripted"
    frame = table.to_pandas()
    (episode,) = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(frame) == 4 * (episode["steps"] + 1)
    uavs = frame[frame["vehicle"] != "target"]
    assert uavs["bank_deg"].notna().all() and (uavs["saturated"].notna()).all()
    checked = achieved_from_velocities(frame, 0.5).dropna(subset=["ax_check", "ax_achieved"])
    np.testing.assert_allclose(checked["ax_achieved"], checked["ax_check"], atol=1e-9)
