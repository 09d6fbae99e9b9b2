"""MAVLink: a pymavlink receiver on loopback, tlogs read back by pymavlink and mavlogdump, signing,
a headless MAVProxy relay, bad input."""

import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink
from typer.testing import CliRunner

from harness.cli import app
from harness.sinks.record import read_record
from harness.world.geodetic import ArenaFrame
from harness.world.scenario import HomePosition

BIN = Path(sys.executable).parent


def invoke(*args):
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    return result


@pytest.fixture(scope="module")
def jsbsim_record(tmp_path_factory):
    out = tmp_path_factory.mktemp("js")
    invoke("evaluate", "level1", "--backend", "jsbsim", "--episodes", "1", "--seed", "3", "--record", "--out", out,
           "--workers", "1")
    return out / "steps.parquet"


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Receiver:
    """A ground station's end: every MAVLink 2 message on a UDP port, parsed; answers the first
    HEARTBEAT of system 1 with a PARAM_REQUEST_LIST."""

    def __init__(self, port: int, key: bytes | None = None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.2)
        self.parser = mavlink.MAVLink(None, srcSystem=255, srcComponent=0)
        self.parser.robust_parsing = True
        if key is not None:
            self.parser.signing.secret_key = key
        self.messages = []
        self.asked = False
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        while not self.stop.is_set():
            try:
                data, sender = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            for message in self.parser.parse_buffer(data) or []:
                if message.get_type() == "BAD_DATA":
                    continue
                self.messages.append(message)
                if not self.asked and message.get_type() == "HEARTBEAT" and message.get_srcSystem() == 1:
                    self.asked = True
                    request = mavlink.MAVLink_param_request_list_message(1, 1)
                    self.sock.sendto(request.pack(mavlink.MAVLink(None, srcSystem=255, srcComponent=190)), sender)

    def close(self):
        self.stop.set()
        self.thread.join()
        self.sock.close()


def streamed(record) -> list:
    """Every message a pymavlink receiver on loopback gets from ``harness stream RECORD`` (40x real time)."""
    port = free_port()
    receiver = Receiver(port)
    try:
        invoke("stream", record, "--mavlink", f"udpout:127.0.0.1:{port}", "--speed", "40")
        time.sleep(0.3)
    finally:
        receiver.close()
    return receiver.messages


def positions_by_step(messages, metadata, system: int, last_step: int = 10**9):
    """GLOBAL_POSITION_INT of one system at the decision steps of the first episode (after 1 s idle)."""
    frame = ArenaFrame.from_home(HomePosition(**metadata["home"]))
    out = {}
    for m in messages:
        if m.get_type() == "GLOBAL_POSITION_INT" and m.get_srcSystem() == system:
            t = m.time_boot_ms / 1000.0 - 1.0
            step = round(t / metadata["dt"])
            if abs(t - step * metadata["dt"]) < 1e-6 and 0 <= step <= last_step:
                out.setdefault(step, frame.to_arena(m.lat / 1e7, m.lon / 1e7))
    return out


def test_a_receiver_sees_four_systems_positions_attitude_heartbeats_and_parameters(jsbsim_record):
    table, metadata = read_record(jsbsim_record)
    rows = table.to_pandas()
    messages = streamed(jsbsim_record)
    heartbeats = [m for m in messages if m.get_type() == "HEARTBEAT"]
    kinds = {m.get_srcSystem(): m.type for m in heartbeats}
    assert kinds == {1: mavlink.MAV_TYPE_FIXED_WING, 2: mavlink.MAV_TYPE_FIXED_WING, 3: mavlink.MAV_TYPE_FIXED_WING,
                     4: mavlink.MAV_TYPE_QUADROTOR}
    assert all(m.autopilot == mavlink.MAV_AUTOPILOT_GENERIC and m.get_srcComponent() == 1 for m in heartbeats)
    armed = [bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED) for m in heartbeats if m.get_srcSystem() == 1]
    assert armed[0] is False and True in armed and armed[-1] is False  # idle, the episode, idle
    sim_s = max(m.time_boot_ms for m in messages if m.get_type() == "GLOBAL_POSITION_INT") / 1000.0
    for system in (1, 2, 3, 4):  # at least one heartbeat per simulated second, each system
        times = sorted(m.time_boot_ms for m in messages if m.get_type() == "ATTITUDE" and m.get_srcSystem() == system)
        assert len([m for m in heartbeats if m.get_srcSystem() == system]) >= int(sim_s), system
        assert times
    for system, vehicle in enumerate(("uav_0", "uav_1", "uav_2", "target"), start=1):
        mine = rows[(rows["vehicle"] == vehicle)].set_index("step")
        got = positions_by_step(messages, metadata, system)
        assert len(got) == len(mine), vehicle
        error = max(np.hypot(x - mine.loc[k, "x"], y - mine.loc[k, "y"]) for k, (x, y) in got.items())
        assert error < 1.0, (vehicle, error)
    uav = rows[rows["vehicle"] == "uav_1"].set_index("step")
    rolls = {round((m.time_boot_ms / 1000.0 - 1.0) / metadata["dt"]): m for m in messages
             if m.get_type() == "ATTITUDE" and m.get_srcSystem() == 2}
    worst = max(max(abs(np.degrees(m.roll) - uav.loc[k, "roll_deg"]), abs(np.degrees(m.pitch) - uav.loc[k, "pitch_deg"]))
                for k, m in rolls.items() if k in uav.index and abs((m.time_boot_ms / 1000 - 1.0) / 0.5 - k) < 1e-6)
    assert worst < 0.5
    values = [m for m in messages if m.get_type() == "PARAM_VALUE" and m.get_srcSystem() == 1]
    names = {m.param_id: m.param_value for m in values}
    assert {"DT", "V_MIN", "V_MAX", "AY_MAX", "R_CAP", "R_SAFE"} <= set(names) and names["DT"] == pytest.approx(0.5)
    texts = [m.text for m in messages if m.get_type() == "STATUSTEXT"]
    assert any("starts" in t for t in texts) and any("obstacle" in t or "capture circle" in t for t in texts)


def test_a_flown_stream_writes_a_tlog_that_pymavlink_and_mavlogdump_read(tmp_path):
    from pymavlink import mavutil

    tlog, out = tmp_path / "run.tlog", tmp_path / "run"
    before = time.time()
    invoke("stream", "level1", "--policy", "scripted", "--episodes", "2", "--seed", "4", "--speed", "max", "--tlog",
           tlog, "--record", "--out", out)
    table, metadata = read_record(out / "steps.parquet")
    log = mavutil.mavlink_connection(str(tlog))
    stamps, systems, positions = [], set(), []
    while (m := log.recv_match()) is not None:
        stamps.append(m._timestamp)
        systems.add(m.get_srcSystem())
        if m.get_type() == "GLOBAL_POSITION_INT":
            positions.append(m)
    assert systems == {1, 2, 3, 4} and stamps == sorted(stamps)
    assert before - 1 <= stamps[0] and stamps[-1] <= time.time() + 120  # wall-clock start plus simulated time
    mine = table.to_pandas().query("vehicle == 'uav_2' and episode == 0").set_index("step")
    got = positions_by_step(positions, metadata, 3, last_step=int(mine.index.max()))
    assert len(got) == len(mine)
    assert max(np.hypot(x - mine.loc[k, "x"], y - mine.loc[k, "y"]) for k, (x, y) in got.items()) < 1.0
    dump = subprocess.run([sys.executable, str(BIN / "mavlogdump.py"), "--types", "GLOBAL_POSITION_INT",
                           "--show-source", str(tlog)], capture_output=True, text=True, timeout=120)
    assert dump.returncode == 0, dump.stderr
    lines = [line for line in dump.stdout.splitlines() if "GLOBAL_POSITION_INT" in line]
    assert {f"srcSystem={s}" for s in (1, 2, 3, 4)} <= {part for line in lines for part in line.replace(",", " ").split()}


def test_signed_packets_pass_with_the_key_and_are_dropped_with_another(tmp_path, jsbsim_record):
    key, other = tmp_path / "key", tmp_path / "other"
    key.write_text("a shared passphrase\n")
    other.write_bytes(bytes(range(32)))
    tlog = tmp_path / "signed.tlog"
    invoke("record", "to-tlog", jsbsim_record, "--out", tlog, "--signing-key", key)
    raw = tlog.read_bytes()
    import hashlib

    def parsed(secret):
        """(packets accepted, packets in the log) by a receiver holding ``secret``."""
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True
        parser.signing.secret_key = secret
        good, packets, offset = 0, 0, 0
        while offset < len(raw):  # each entry: 8-byte time, then a signed MAVLink 2 packet
            length = raw[offset + 9]
            packet = raw[offset + 8: offset + 8 + 12 + length + 13]
            offset += 8 + 12 + length + 13
            packets += 1
            for m in parser.parse_buffer(packet) or []:
                good += m.get_type() != "BAD_DATA"
        return good, packets

    accepted, packets = parsed(hashlib.sha256(b"a shared passphrase").digest())
    assert packets > 1000 and accepted == packets
    assert parsed(other.read_bytes()) == (0, packets)


@pytest.mark.skipif(shutil.which("mavproxy.py", path=str(BIN)) is None and shutil.which("mavproxy.py") is None,
                    reason="MAVProxy is not installed (pip install --no-deps MAVProxy beside pymavlink, pyserial)")
def test_a_headless_mavproxy_receives_and_forwards_the_stream(tmp_path, jsbsim_record):
    pytest.importorskip("serial", reason="MAVProxy needs pyserial")
    mavproxy = shutil.which("mavproxy.py", path=str(BIN)) or shutil.which("mavproxy.py")
    inlet, outlet = free_port(), free_port()
    receiver = Receiver(outlet)
    proxy = subprocess.Popen([sys.executable, mavproxy, f"--master=udpin:127.0.0.1:{inlet}",
                              f"--out=udpout:127.0.0.1:{outlet}", "--daemon", "--default-modules=link,output",
                              f"--state-basedir={tmp_path}"], cwd=tmp_path, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(2.0)  # MAVProxy listening
        assert proxy.poll() is None, proxy.communicate()[0]
        invoke("stream", jsbsim_record, "--mavlink", f"udpout:127.0.0.1:{inlet}", "--speed", "20")
        time.sleep(1.0)
    finally:
        proxy.terminate()
        try:
            output = proxy.communicate(timeout=10)[0]
        except subprocess.TimeoutExpired:
            proxy.kill()
            output = proxy.communicate()[0]
        receiver.close()
    forwarded = {(m.get_srcSystem(), m.get_type()) for m in receiver.messages}
    for system in (1, 2, 3, 4):
        assert (system, "HEARTBEAT") in forwarded and (system, "GLOBAL_POSITION_INT") in forwarded, output[-2000:]


@pytest.mark.parametrize("args, needle", [
    (["--mavlink", "nonsense"], "--mavlink: expected udpout:HOST:PORT"),
    (["--mavlink", "udpout:127.0.0.1:99999"], "port from 1 to 65535"),
    (["--mavlink", "udpout:127.0.0.1:14550", "--signing-key", "/no/such/key"], "--signing-key: /no/such/key"),
    (["--speed", "fast", "--mavlink", "udpout:127.0.0.1:14550"], "--speed: expected 'max'"),
])
def test_bad_stream_input_is_one_line(jsbsim_record, args, needle):
    result = CliRunner().invoke(app, ["stream", str(jsbsim_record), *args])
    assert result.exit_code == 2, result.output
    message = result.stderr.strip()
    assert message.count("\n") == 0 and needle in message, message


def test_a_record_of_another_schema_is_refused(tmp_path, jsbsim_record):
    import pyarrow.parquet as pq

    table = pq.read_table(jsbsim_record)
    old = table.replace_schema_metadata({b"harness": b'{"schema": "harness-record/0"}'})
    pq.write_table(old, tmp_path / "old.parquet")
    for args in (["stream", tmp_path / "old.parquet", "--tlog", tmp_path / "x.tlog"],
                 ["record", "to-tlog", tmp_path / "old.parquet", "--out", tmp_path / "x.tlog"]):
        result = CliRunner().invoke(app, [str(a) for a in args])
        assert result.exit_code == 2 and "harness-record/0" in result.stderr, result.output
    assert not (tmp_path / "x.tlog").exists()


@pytest.mark.slow
def test_ten_minutes_in_real_time_lose_no_message_and_keep_the_pace(tmp_path):
    """Four vehicles at 10 Hz for 10 simulated minutes, paced to real time, on loopback."""
    from harness.sinks.mavlink import stream_record

    invoke("evaluate", "level3", "--episodes", "60", "--seed", "8", "--record", "--out", tmp_path, "--workers", "1")
    table, metadata = read_record(tmp_path / "steps.parquet")
    lengths = table.to_pandas().groupby("episode")["time_s"].max()
    chosen = list(lengths.index[: int(np.searchsorted(np.cumsum(lengths.to_numpy() + 1.0), 600.0)) + 1])
    port = free_port()
    receiver = Receiver(port)
    start = time.perf_counter()
    try:
        counts = stream_record(table, metadata, f"udpout:127.0.0.1:{port}", 10.0, 1.0, episodes=chosen)
        wall = time.perf_counter() - start
        time.sleep(0.5)
    finally:
        receiver.close()
    assert counts["sim_time_s"] >= 600.0
    sequences = {}
    for m in receiver.messages:
        sequences.setdefault(m.get_srcSystem(), []).append(m.get_seq())
    received = sum(len(v) for v in sequences.values())
    lost = 0
    for seqs in sequences.values():
        lost += sum((b - a - 1) % 256 for a, b in zip(seqs, seqs[1:]))
    print(f"\nstreamed {counts['messages']} messages over {counts['sim_time_s']:.1f} s simulated in {wall:.2f} s; "
          f"received {received}, lost {lost}; pace {wall / counts['sim_time_s']:.5f}")
    assert lost == 0 and received == counts["messages"]  # every message sent (parameter answers included) arrived
    assert abs(wall / counts["sim_time_s"] - 1.0) < 0.01, (wall, counts["sim_time_s"])


def test_a_jsbsim_stream_sends_the_aircrafts_own_states_between_decision_steps(tmp_path):
    from pymavlink import mavutil

    tlog, out = tmp_path / "js.tlog", tmp_path / "js"
    invoke("stream", "level1", "--backend", "jsbsim", "--episodes", "1", "--seed", "3", "--speed", "max", "--tlog",
           tlog, "--record", "--out", out)
    table, metadata = read_record(out / "steps.parquet")
    uav = table.to_pandas().query("vehicle == 'uav_0'").set_index("step")
    log = mavutil.mavlink_connection(str(tlog))
    rolls = {}
    while (m := log.recv_match(type="ATTITUDE")) is not None:
        if m.get_srcSystem() == 1:
            rolls[round(m.time_boot_ms / 100)] = np.degrees(m.roll)  # tenths of a second, 1 s of idle first
    at_steps = [(rolls[10 + 5 * k], uav.loc[k, "roll_deg"]) for k in uav.index if 10 + 5 * k in rolls]
    assert len(at_steps) == len(uav) and max(abs(a - b) for a, b in at_steps) < 0.5
    # Between two steps the roll is the aircraft's, not a straight line between the steps' rolls.
    linear = [abs(rolls[10 + 5 * k + j] - (uav.loc[k, "roll_deg"] * (5 - j) + uav.loc[k + 1, "roll_deg"] * j) / 5)
              for k in uav.index[:-1] for j in (1, 2, 3, 4)]
    assert max(linear) > 0.5


def test_a_listening_address_serves_all_four_systems_to_the_station_that_calls(jsbsim_record):
    port = free_port()
    station = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    station.settimeout(0.2)
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    seen = set()
    stream = threading.Thread(target=invoke, args=("stream", jsbsim_record, "--mavlink", f"udpin:127.0.0.1:{port}",
                                                   "--speed", "5"))
    stream.start()
    request = mavlink.MAVLink_param_request_list_message(0, 0).pack(mavlink.MAVLink(None, srcSystem=255))
    try:
        deadline, asked = time.monotonic() + 60, 0.0
        while stream.is_alive() and time.monotonic() < deadline:
            if time.monotonic() - asked > 0.5:  # the ground station calls; the stream answers it
                station.sendto(request, ("127.0.0.1", port))
                asked = time.monotonic()
            try:
                data = station.recv(65536)
            except (socket.timeout, ConnectionRefusedError):
                continue
            seen |= {(m.get_srcSystem(), m.get_type()) for m in parser.parse_buffer(data) or []}
    finally:
        stream.join(timeout=60)
        station.close()
    for system in (1, 2, 3, 4):
        assert (system, "HEARTBEAT") in seen and (system, "PARAM_VALUE") in seen, system


def test_heights_above_home_vertical_speed_body_rates_and_long_texts_as_ground_stations_read_them(jsbsim_record):
    table, metadata = read_record(jsbsim_record)
    messages = streamed(jsbsim_record)
    positions = [m for m in messages if m.get_type() == "GLOBAL_POSITION_INT" and m.get_srcSystem() == 1]
    home_mm = metadata["home"]["altitude_m"] * 1000
    assert all(abs(m.relative_alt - (m.alt - home_mm)) <= 1 for m in positions)
    assert max(abs(m.relative_alt) for m in positions) < 50_000 < min(m.alt for m in positions)
    assert any(m.vz != 0 for m in positions)  # the aircraft's vertical speed, not a constant 0
    attitude = [m for m in messages if m.get_type() == "ATTITUDE" and m.get_srcSystem() == 1]
    assert max(abs(m.rollspeed) for m in attitude) > 0.05 and max(abs(m.yawspeed) for m in attitude) > 0.05
    hud = [m for m in messages if m.get_type() == "VFR_HUD" and m.get_srcSystem() == 1]
    assert any(m.climb != 0 for m in hud)
    # A STATUSTEXT over 50 bytes arrives in chunks of one id that join to the whole text.
    chunks: dict = {}
    for m in messages:
        if m.get_type() == "STATUSTEXT" and m.get_srcSystem() == 4 and m.id:
            chunks.setdefault(m.id, []).append(m)
    assert chunks
    for parts in chunks.values():
        assert [m.chunk_seq for m in parts] == list(range(len(parts)))
        text = "".join(m.text for m in parts)
        assert len(text) > 50 and text.startswith("capture circle") and text.endswith("obstacles"), text
