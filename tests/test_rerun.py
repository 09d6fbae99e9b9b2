"""rerun recordings: read back with `rerun rrd print` (entity paths, row counts, values), verified
with `rerun rrd verify`; never compared by bytes (two identical runs give different files)."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from harness.cli import app
from harness.sinks.record import read_record

RERUN = Path(sys.executable).with_name("rerun")


def invoke(*args):
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    return result


def _seconds(text: str) -> float:
    """An ISO-8601 duration as rerun prints it (P0D, PT26.5S, PT1M5.5S)."""
    if text in ("P0D", "PT0S"):
        return 0.0
    match = re.fullmatch(r"PT(?:(\d+)H)?(?:(\d+)M)?(?:([\d.]+)S)?", text)
    assert match, text
    h, m, s = (float(g) if g else 0.0 for g in match.groups())
    return 3600 * h + 60 * m + s


def chunks(path: Path) -> dict:
    """{entity path: [(time or None, [data cells]) per row]} from `rerun rrd print -vvv`."""
    text = subprocess.run([str(RERUN), "rrd", "print", "-vvv", str(path)], capture_output=True, text=True,
                          check=True, timeout=120).stdout
    out: dict = {}
    entity = None
    for line in text.splitlines():
        if line.startswith("Chunk("):
            entity = line.split(" - ")[1].strip()
            out.setdefault(entity, [])
        elif entity and line.startswith("│ │ row_"):
            cells = [c.strip() for c in line.strip("│ ").split("┆")]
            timed = len(cells) > 1 and re.fullmatch(r"P.*", cells[1]) is not None
            out[entity].append((_seconds(cells[1]) if timed else None, cells[2:] if timed else cells[1:]))
    return out


def numbers(cell: str) -> list[float]:
    return [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", cell)]


pytestmark = pytest.mark.skipif(not RERUN.is_file(), reason="the rerun command is not beside this interpreter")


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    out = tmp_path_factory.mktemp("rr")
    invoke("evaluate", "level1", "--backend", "jsbsim", "--episodes", "2", "--seed", "3", "--record", "--out", out,
           "--rrd", out / "run.rrd", "--workers", "1")
    return out


def test_evaluate_rrd_holds_the_record_paths_poses_series_and_events(evaluated):
    rrd = evaluated / "run.rrd"
    assert subprocess.run([str(RERUN), "rrd", "verify", str(rrd)], capture_output=True, timeout=120).returncode == 0
    content = chunks(rrd)
    table, metadata = read_record(evaluated / "steps.parquet")
    frame = table.to_pandas()
    root = "/level1/jsbsim"
    assert f"{root}/arena" in content
    for episode in (0, 1):
        base = f"{root}/episode_{episode}"
        rows = frame[frame["episode"] == episode]
        for vehicle in ("uav_0", "uav_1", "uav_2", "target"):
            mine = rows[rows["vehicle"] == vehicle].sort_values("step")
            points = content[f"{base}/{vehicle}"]
            assert len(points) == len(mine)
            got = np.array([numbers(cells[0]) for _, cells in points])
            assert np.abs(got[:, 0] - mine["x"].to_numpy()).max() < 0.01  # Position3D is float32
            assert np.abs(got[:, 1] - mine["y"].to_numpy()).max() < 0.01
            assert [t for t, _ in points] == pytest.approx(mine["time_s"].tolist())
            assert len(content[f"{base}/{vehicle}/pose"]) == len(mine)
            assert f"{base}/{vehicle}/path" in content
        bank = content[f"{base}/uav_1/series/bank_deg"]
        recorded = rows[rows["vehicle"] == "uav_1"].sort_values("step")["bank_deg"].to_numpy()
        assert np.array([numbers(c[0])[0] for _, c in bank]) == pytest.approx(recorded, abs=1e-4)
        for quantity in ("ay_cmd", "ay_achieved", "load_factor", "altitude_m", "speed"):
            assert content[f"{base}/uav_0/series/{quantity}"], quantity
        events = [cells[0].strip("[]") for _, cells in content[f"{base}/events"]]
        expected = rows[rows["event"] != ""]
        assert sorted(events) == sorted(f"{v}: {e}" for v, e in zip(expected["vehicle"], expected["event"]))
        assert len(content[f"{base}/capture_circle"]) == len(rows[rows["vehicle"] == "target"])
        obstacles = metadata["obstacles"][str(episode)]
        if obstacles:
            (_, cells), = content[f"{base}/obstacles"]
            radii = [c for c in cells if c.startswith("[") and len(numbers(c)) == len(obstacles)]
            assert any(numbers(c) == pytest.approx([o[2] for o in obstacles], abs=1e-3) for c in radii), cells


def test_validate_rrd_puts_every_backend_side_by_side_and_to_rrd_reads_records(tmp_path, evaluated):
    invoke("validate", "level1", "--policy", "scripted", "--episodes", "2", "--seed", "3", "--no-turn-sweep",
           "--out", tmp_path / "v", "--rrd", tmp_path / "v.rrd", "--workers", "1")
    roots = {entity.split("/")[2] for entity in chunks(tmp_path / "v.rrd") if entity.startswith("/level1/")}
    assert {"pointmass", "jsbsim"} <= roots
    invoke("record", "to-rrd", evaluated / "steps.parquet", "--out", tmp_path / "one.rrd", "--episodes", "1")
    content = chunks(tmp_path / "one.rrd")
    assert "/level1/jsbsim/episode_0/uav_0" in content and not any("episode_1" in e for e in content)


def test_a_record_of_another_schema_is_refused_and_nothing_is_written(tmp_path, evaluated):
    import pyarrow.parquet as pq

    table = pq.read_table(evaluated / "steps.parquet")
    pq.write_table(table.replace_schema_metadata({b"harness": b'{"schema": "harness-record/0"}'}), tmp_path / "old.parquet")
    result = CliRunner().invoke(app, ["record", "to-rrd", str(tmp_path / "old.parquet"), "--out", str(tmp_path / "x.rrd")])
    assert result.exit_code == 2 and result.stderr.count("\n") == 1 and "harness-record/0" in result.stderr
    assert not (tmp_path / "x.rrd").exists()


def test_replay_rrd_draws_the_recorded_and_the_replayed_paths(tmp_path):
    invoke("evaluate", "level1", "--episodes", "2", "--seed", "5", "--record", "--out", tmp_path / "pm", "--workers", "1")
    plain = invoke("replay", tmp_path / "pm" / "steps.parquet", "--json", "--workers", "1").stdout
    drawn = invoke("replay", tmp_path / "pm" / "steps.parquet", "--json", "--workers", "1", "--rrd",
                   tmp_path / "rep.rrd").stdout
    assert plain == drawn  # the figures do not change
    content = chunks(tmp_path / "rep.rrd")
    table, _ = read_record(tmp_path / "pm" / "steps.parquet")
    rows = table.to_pandas().query("episode == 0 and vehicle == 'uav_0'")
    recorded, replayed = (content[f"/level1/{run}/episode_0/uav_0"] for run in ("recorded_pointmass", "replayed_jsbsim"))
    assert len(recorded) == len(replayed) == len(rows)
    assert numbers(replayed[0][1][0])[:2] == pytest.approx(numbers(recorded[0][1][0])[:2], abs=0.01)  # same start
    end_gap = np.hypot(*(np.array(numbers(replayed[-1][1][0])[:2]) - np.array(numbers(recorded[-1][1][0])[:2])))
    assert end_gap > 1.0  # JSBSim does not fly the point mass's path
