"""Bad input keeps the promise: a one-line error naming the file and field, exit 2, nothing written."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from safetensors.numpy import load_file, save_file
from typer.testing import CliRunner

from harness.cli import app

SHIPPED = Path(__file__).resolve().parents[1] / "policies" / "level0"


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def one_line_error(result, *needles):
    assert result.exit_code == 2, (result.exit_code, result.output)
    message = result.stderr.strip()
    assert message.count("\n") == 0 and message.startswith("harness: error: "), message
    for needle in needles:
        assert needle in message, (needle, message)
    return message


SCENARIOS = {
    "obstacles-too-big.yaml": ("level: 1\nparams: {obstacle_radius_min: 400, obstacle_radius_max: 450}\n",
                               "collision-free initial geometry"),
    "tiny-arena.yaml": ("level: 0\nparams: {arena_width: 1.0e-6}\n", "params.arena_width"),
    "huge-arena.yaml": ("level: 0\nparams: {arena_width: 1.0e300}\n", "params.arena_width"),
    "inf-arena.yaml": ("level: 0\nparams: {arena_height: .inf}\n", "params.arena_height"),
    "aircraft-path.yaml": ("level: 0\njsbsim: {aircraft: ../../etc}\n", "jsbsim.aircraft: aircraft '../../etc': no such folder"),
    "aircraft-unknown.yaml": ("level: 0\njsbsim: {aircraft: no-such-plane}\n", "aircraft 'no-such-plane': no shipped airframe of that name"),
    "altitude.yaml": ("level: 0\nhome: {altitude_m: 1.0e9}\n", "home.altitude_m"),
    "nan-reward.yaml": ("level: 0\nparams:\n  rewards: {mu_c: .nan}\n", "params.rewards.mu_c"),
    "nan-heading.yaml": ("level: 0\ninitial_state:\n  uav_0: {x: 100, y: 100, heading_deg: .nan, speed: 20}\n"
                         "  uav_1: {x: 200, y: 100, speed: 20}\n  uav_2: {x: 300, y: 100, speed: 20}\n"
                         "  target: {x: 500, y: 500}\n", "initial_state.uav_0.heading_deg"),
    "nan-stall.yaml": ("level: 0\njsbsim:\n  upset: {stall_margin_deg: .nan}\n", "jsbsim.upset.stall_margin_deg"),
    "inside-obstacle.yaml": ("level: 1\ninitial_state:\n  uav_0: {x: 300, y: 300, speed: 20}\n"
                             "  uav_1: {x: 100, y: 100, speed: 20}\n  uav_2: {x: 100, y: 200, speed: 20}\n"
                             "  target: {x: 700, y: 700}\nobstacles:\n  - {x: 310, y: 300, radius: 50}\n",
                             "initial_state.uav_0: starts"),
    "same-point.yaml": ("level: 0\ninitial_state:\n  uav_0: {x: 100, y: 100, speed: 20}\n"
                        "  uav_1: {x: 100, y: 100, speed: 20}\n  uav_2: {x: 300, y: 100, speed: 20}\n"
                        "  target: {x: 500, y: 500}\n", "initial_state.uav_1: starts 0 m from uav_0"),
    "empty.yaml": ("# only a comment\n", "empty"),
    "duplicate.yaml": ("level: 1\nseed: 3\nlevel: 2\n", "duplicate key 'level'"),
    "home-moved.yaml": ("level: 0\njsbsim:\n  home: {altitude_m: 300}\n", "jsbsim.home: moved"),
}


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scenario_check_builds_what_evaluate_would(tmp_path, name):
    text, needle = SCENARIOS[name]
    path = tmp_path / name
    path.write_text(text)
    one_line_error(run("scenario", "check", path), name, needle)
    out = tmp_path / "out"
    one_line_error(run("evaluate", path, "--episodes", "2", "--out", out), needle)
    assert not out.exists() or not any(out.iterdir())


def test_a_path_is_a_path_and_only_a_bare_name_is_a_shipped_scenario(tmp_path):
    one_line_error(run("evaluate", "/no/such/dir/pinch-gap.yaml", "--episodes", "1"), "/no/such/dir/pinch-gap.yaml")
    assert run("evaluate", "pinch-gap", "--episodes", "1").exit_code == 0


def test_oversized_and_special_files_are_refused_before_parsing(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("obstacles:\n" + "  - {x: 1, y: 1, radius: 1}\n" * 60_000)
    one_line_error(run("scenario", "check", big), "larger than")
    one_line_error(run("scenario", "check", "/dev/zero"), "/dev/zero: not a regular file")


@pytest.mark.parametrize("out", ["", "/dev/null", "FILE"])
def test_out_is_checked_before_any_work(tmp_path, out):
    if out == "FILE":
        out = tmp_path / "a-file"
        out.write_text("keep me")
    one_line_error(run("evaluate", "level0", "--episodes", "100000", "--out", out), "--out")
    if isinstance(out, Path):
        assert out.read_text() == "keep me"
    one_line_error(run("crossplay", "level0", "--pursuers", "scripted", "--targets", "stationary",
                       "--episodes", "100000", "--out", out), "--out")


def test_a_rerun_removes_the_old_completion_marker_first(tmp_path):
    out = tmp_path / "run"
    assert run("evaluate", "level0", "--episodes", "3", "--out", out).exit_code == 0
    assert (out / "summary.json").is_file()
    assert oct((out / "summary.json").stat().st_mode & 0o777) != oct(0o600)  # the usual permissions
    # A rerun that fails after the folder check leaves no old summary beside it.
    result = run("evaluate", "level0", "--episodes", "3", "--out", out, "--policy", SHIPPED, "--backend", "jsbsim",
                 "--scripted", "orbit_exponent=3")
    assert result.exit_code == 2 and (out / "summary.json").is_file()  # refused before the folder is touched
    assert run("evaluate", "level0", "--episodes", "3", "--out", out, "--record").exit_code == 0
    assert (out / "steps.parquet").is_file()
    assert run("evaluate", "level0", "--episodes", "3", "--out", out).exit_code == 0
    assert not (out / "steps.parquet").exists()  # no stale record beside a run that recorded none
    assert json.loads((out / "summary.json").read_text())["record"] is None


def test_record_needs_an_out_folder():
    one_line_error(run("evaluate", "level0", "--episodes", "2", "--record"), "--record")


@pytest.mark.parametrize("args, needle", [
    (["turn-sweep", "--speeds", "nan"], "--speeds"),
    (["turn-sweep", "--ay", "inf"], "--ay"),
    (["turn-sweep", "--backend", "jsbsim", "--speeds", "1e9"], "--speeds"),
    (["bench", "world", "--batches", "0"], "--batches"),
    (["evaluate", "level0", "--episodes", str(10**30)], "--episodes"),
    (["airframe", "envelope", "--aircraft", "../etc"], "aircraft '../etc'"),
    (["autopilot", "design", "--aircraft", "no-such-plane"], "--aircraft: aircraft 'no-such-plane'"),
    (["train", "--out", "RUN", "--reward-forms", "sparse"], "--reward-forms"),
])
def test_bad_options(tmp_path, args, needle):
    one_line_error(run(*[tmp_path / "run" if a == "RUN" else a for a in args]), needle)


def _policy_copy(tmp_path: Path) -> Path:
    folder = tmp_path / "policy"
    shutil.copytree(SHIPPED, folder)
    return folder


def _edit_tensors(folder: Path, edit) -> None:
    tensors = dict(load_file(str(folder / "actors.safetensors")))
    edit(tensors)
    save_file(tensors, str(folder / "actors.safetensors"))


def _edit_card(folder: Path, edit) -> None:
    card = yaml.safe_load((folder / "card.yaml").read_text())
    edit(card)
    (folder / "card.yaml").write_text(yaml.safe_dump(card))


POLICY_FAULTS = {
    "missing bias": (lambda f: _edit_tensors(f, lambda t: t.pop("pursuer.1.bias")), "pursuer.1.bias missing"),
    "bias shape": (lambda f: _edit_tensors(f, lambda t: t.update({"pursuer.0.bias": np.zeros(3, np.float32)})),
                   "pursuer.0.bias: expected shape"),
    "1-D weight": (lambda f: _edit_tensors(f, lambda t: t.update({"pursuer.0.weight": np.zeros(34, np.float32)})),
                   "expected 2 dimensions"),
    "three outputs": (lambda f: _edit_tensors(f, lambda t: t.update({
        "pursuer.2.weight": np.zeros((3, t["pursuer.2.weight"].shape[1]), np.float32),
        "pursuer.2.bias": np.zeros(3, np.float32)})), "3 outputs"),
    "NaN weight": (lambda f: _edit_tensors(f, lambda t: t["target.0.weight"].__setitem__((0, 0), np.nan)),
                   "NaN or infinite"),
    "action list": (lambda f: _edit_card(f, lambda c: c.update({"action": [2]})), "action: expected a mapping"),
    "name list": (lambda f: _edit_card(f, lambda c: c.update({"name": ["a", "b"]})), "name: expected a string"),
    "binary card": (lambda f: (f / "card.yaml").write_bytes(b"\xff\xfe\x00\x81" * 50), "not UTF-8"),
    "pickle weights": (lambda f: (f / "actors.safetensors").write_bytes(b"\x80\x04\x95" + b"\x00" * 64),
                       "not a safetensors file"),
}


@pytest.mark.parametrize("fault", sorted(POLICY_FAULTS))
def test_malformed_policy_folders(tmp_path, fault):
    folder = _policy_copy(tmp_path)
    make, needle = POLICY_FAULTS[fault]
    make(folder)
    one_line_error(run("evaluate", "level0", "--policy", folder, "--episodes", "2"), needle)
    if fault in ("binary card", "action list", "name list"):
        one_line_error(run("policy", "info", folder), needle)
    if fault in ("pickle weights", "binary card", "missing bias"):
        one_line_error(run("policy", "export-onnx", folder, "--out", tmp_path / "onnx"), needle)


@pytest.mark.parametrize("fault, needle", [
    ("bad xml", "XML parse error"), ("no engine", "see its messages on stderr"),
    ("no gains", "see its messages on stderr"), ("bad gains", "autopilot-gains.xml"),
])
def test_a_broken_aircraft_folder_is_one_error_and_jsbsim_text_stays_off_stdout(tmp_path, capfd, fault, needle):
    from harness.airframe.model import AircraftError, load_aircraft

    source = Path(__file__).resolve().parents[1] / "aircraft" / "aerosonde-uav"
    root = tmp_path / "aircraft"
    shutil.copytree(source, root / "aerosonde-uav")
    folder = root / "aerosonde-uav"
    if fault == "bad xml":
        path = folder / "aerosonde-uav.xml"
        path.write_text(path.read_text().replace("</fdm_config>", "</fdm_conf"))
    elif fault == "no engine":
        for engine in (folder / "Engines").iterdir():
            engine.unlink()
    elif fault == "no gains":
        (folder / "Systems" / "autopilot-gains.xml").unlink()
    else:
        (folder / "Systems" / "autopilot-gains.xml").write_text("<system><broken")
    with pytest.raises(AircraftError) as error:
        load_aircraft("aerosonde-uav", root=root)
    message = str(error.value)
    assert message.count("\n") == 0 and "aerosonde-uav" in message
    assert needle in message or needle in capfd.readouterr().err
    assert capfd.readouterr().out == ""


@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM"])
def test_an_interrupted_evaluation_says_what_was_kept(tmp_path, signal_name):
    import signal
    import subprocess
    import time

    from conftest import HARNESS

    if HARNESS is None:
        pytest.skip("the installed harness script is not on PATH")
    out = tmp_path / "run"
    proc = subprocess.Popen([HARNESS, "evaluate", "level3", "--episodes", "1000000", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not out.exists() and time.monotonic() < deadline:  # the folder is checked (made) before flying
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(getattr(signal, signal_name))
    try:
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:  # never leave a run behind for the next test
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, stderr
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("harness: error: interrupted: ") and last.endswith("continue with --resume"), stderr
    kept = int(last.removeprefix("harness: error: interrupted: ").split()[0])
    journal = out / "episodes.jsonl"
    assert (journal.read_text().count("\n") if journal.exists() else 0) == kept  # what it says is there
    assert not (out / "summary.json").exists()  # the folder does not look complete


@pytest.mark.parametrize("args, needle", [
    (["evaluate", "level0", "--policy", "scripted", "--episodes", "0"], "evaluate: Invalid value for '--episodes'"),
    (["evaluate", "level0", "--policy", "scripted", "--seed", "-1"], "evaluate: Invalid value for '--seed'"),
    (["evaluate", "level0", "--policy", "scripted", "--batch", "0"], "evaluate: Invalid value for '--batch'"),
    (["stream", "level0", "--mavlink", "udpout:127.0.0.1:9", "--rate-hz", "0"], "stream: Invalid value for '--rate-hz'"),
    (["evaluate", "level0", "--policy", "scripted", "--bogus"], "No such option: --bogus"),
    (["evaluate"], "evaluate: Missing argument"),
    (["no-such-command"], "No such command"),
])
def test_usage_errors_are_one_line_like_every_other_error(args, needle, tmp_path):
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("harness: error: ") and needle in lines[0], result.output


# ---- the classes of issue 27's bad-input list: one test per class --------------------------------

@pytest.mark.parametrize("section, key", [("", "level"), ("", "capture_steps"), ("params", "max_steps"),
                                          ("params", "laser_noise_m")])
def test_booleans_are_not_numbers(tmp_path, section, key):
    text = "level: 0\n" + (f"{key}: true\n" if not section else f"{section}: {{{key}: true}}\n")
    if key == "level":
        text = "level: true\n"
    path = tmp_path / "bool.yaml"
    path.write_text(text)
    one_line_error(run("scenario", "check", path), key)


@pytest.mark.parametrize("vary, needle", [("seed=1,2", "changes no episode"), ("name=a,b", "changes no episode"),
                                          ("params.laser_noise_m=0,0.0", "give the same scenario")])
def test_a_sweep_that_would_fly_identical_rows_is_refused(tmp_path, vary, needle):
    out = tmp_path / "sweep"
    one_line_error(run("sweep", "level0", "--policy", "scripted", "--vary", vary, "--episodes", 2, "--out", out),
                   "--vary", needle)
    assert not out.exists()


def test_a_seed_beyond_64_bits_is_refused_before_anything_is_written(tmp_path):
    out = tmp_path / "run"
    one_line_error(run("evaluate", "level0", "--episodes", 2, "--seed", 2**70, "--out", out), "--seed")
    assert not out.exists()


def _record(tmp_path):
    out = tmp_path / "rec"
    assert run("evaluate", "level0", "--episodes", 2, "--record", "--out", out).exit_code == 0
    return out / "steps.parquet"


def _rewrite(path, dest, column=None, values=None, metadata=None):
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = json.loads(table.schema.metadata[b"harness"])
    if metadata is not None:
        meta = metadata(meta)
    if column is not None:
        table = table.set_column(table.column_names.index(column), column, values(table))
    table = table.replace_schema_metadata({b"harness": json.dumps(meta).encode()})
    pq.write_table(table, dest)
    return dest


def _nan_x(table):
    import pyarrow as pa

    x = table["x"].to_numpy().copy()
    x[3] = np.nan
    return pa.array(x, pa.float64())


def _inf_y(table):
    import pyarrow as pa

    y = table["y"].to_numpy().copy()
    y[0] = np.inf
    return pa.array(y, pa.float64())


def _text_step(table):
    import pyarrow as pa

    return pa.array([str(v) for v in table["step"].to_pylist()], pa.string())


def _float_episode(table):
    import pyarrow as pa

    return pa.array(table["episode"].to_numpy().astype(float), pa.float64())


def _unknown_vehicle(table):
    import pyarrow as pa

    names = table["vehicle"].cast(pa.string()).to_pylist()
    names[0] = "uav_9"
    return pa.array(names, pa.string())


def _huge_step(table):
    import pyarrow as pa

    steps = table["step"].to_numpy().astype(np.int64)
    steps[-1] = 2**40
    return pa.array(steps, pa.int64())


RECORD_FAULTS = {
    "nan-position": (dict(column="x", values=_nan_x), "column 'x'"),
    "inf-position": (dict(column="y", values=_inf_y), "column 'y'"),
    "text-step": (dict(column="step", values=_text_step), "column 'step'"),
    "float-episode": (dict(column="episode", values=_float_episode), "column 'episode'"),
    "unknown-vehicle": (dict(column="vehicle", values=_unknown_vehicle), "uav_9"),
    "huge-step": (dict(column="step", values=_huge_step), "column 'step'"),
    "dt-zero": (dict(metadata=lambda m: {**m, "dt": 0}), "'dt'"),
    "no-home": (dict(metadata=lambda m: {k: v for k, v in m.items() if k != "home"}), "'home'"),
}


@pytest.fixture(scope="module")
def good_record(tmp_path_factory):
    return _record(tmp_path_factory.mktemp("record"))


@pytest.mark.parametrize("fault", sorted(RECORD_FAULTS))
def test_records_that_cannot_be_drawn_are_refused_by_every_reader(tmp_path, good_record, fault):
    change, needle = RECORD_FAULTS[fault]
    bad = _rewrite(good_record, tmp_path / "bad.parquet", **change)
    for args in (["record", "to-tlog", bad, "--out", tmp_path / "x.tlog"],
                 ["record", "to-rrd", bad, "--out", tmp_path / "x.rrd"],
                 ["replay", bad, "--backend", "pointmass", "--out", tmp_path / "replay"],
                 ["stream", bad, "--tlog", tmp_path / "s.tlog", "--speed", "max"]):
        one_line_error(run(*args), str(bad), needle)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.parquet"]  # nothing written


def test_bad_paper_data_is_refused_before_flying_and_leaves_the_run_alone(tmp_path):
    paper = tmp_path / "paper"
    paper.mkdir()
    (paper / "result.xlsx").write_text("not a workbook")
    (paper / "evaluate").mkdir()
    out = tmp_path / "validation"
    out.mkdir()
    (out / "summary.json").write_text('{"kept": true}')
    one_line_error(run("validate", "level0", "--policy", "scripted", "--episodes", 1, "--no-turn-sweep",
                       "--paper-data", paper, "--out", out), "--paper-data", "evaluate")
    assert (out / "summary.json").read_text() == '{"kept": true}'
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


def test_calibrate_refuses_a_point_mass_record_before_flying(good_record):
    one_line_error(run("calibrate", "--record", good_record), "--record", "JSBSim run record")


def test_stream_refuses_record_on_a_record_source(tmp_path, good_record):
    one_line_error(run("stream", good_record, "--tlog", tmp_path / "s.tlog", "--record", "--out", tmp_path / "o"),
                   "--record", "a record already")
    assert not (tmp_path / "o").exists() and not (tmp_path / "s.tlog").exists()


def test_sigterm_during_to_tlog_says_nothing_was_written(tmp_path):
    import signal
    import subprocess
    import time

    from conftest import HARNESS

    if HARNESS is None:
        pytest.skip("the installed harness script is not on PATH")
    record = tmp_path / "rec"
    assert run("evaluate", "level3", "--episodes", 40, "--record", "--out", record).exit_code == 0
    out = tmp_path / "run.tlog"
    out.write_bytes(b"an older log")
    proc = subprocess.Popen([HARNESS, "record", "to-tlog", str(record / "steps.parquet"), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not any(p.name.startswith(".") for p in tmp_path.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.05)  # the temporary log appears once the record is read
    proc.send_signal(signal.SIGTERM)
    try:
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, stderr
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("harness: error: interrupted; nothing written"), last
    assert out.read_bytes() == b"an older log"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec", "run.tlog"]  # no temporary file left


def test_signing_keys_that_are_not_key_files_are_refused(tmp_path, good_record):
    big = tmp_path / "big.key"
    big.write_bytes(b"x" * 10_000_000)
    for key, needle in ((big, "bytes; a key file holds at most"), ("/dev/zero", "not a regular file"),
                        (tmp_path, "not a regular file")):
        one_line_error(run("record", "to-tlog", good_record, "--out", tmp_path / "x.tlog", "--signing-key", key),
                       "--signing-key", needle)
    assert not (tmp_path / "x.tlog").exists()


def test_a_stream_host_that_does_not_resolve_is_refused_up_front(tmp_path):
    tlog = tmp_path / "s.tlog"
    one_line_error(run("stream", "level0", "--mavlink", "udpout:no-such-host.invalid:14550", "--speed", "max",
                       "--tlog", tlog), "--mavlink", "does not resolve")
    assert not tlog.exists()  # refused before anything flew or was sent
