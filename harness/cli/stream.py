"""``harness stream`` and ``harness record to-tlog | to-rrd``: run records for ground tools."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Optional

import typer

from harness.cli.common import (
    AIRCRAFT_HELP,
    ALLOW_ENVELOPE_HELP,
    MAX_SEED,
    POLICY_HELP,
    _check_buildable,
    _check_envelope,
    _check_output_file,
    _check_rrd,
    _fly,
    _load_scenario,
    _matchup,
    _output_folder,
    _progress,
    _write_rrd,
    app,
    check_backend,
    check_episodes,
    fail,
    record_app,
)


def _speed(text: str) -> Optional[float]:
    if text == "max":
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        fail(f"--speed: expected 'max' or a positive factor of real time (1.0 = real time), got {text!r}")
    return value


@app.command()
def stream(
    source: str = typer.Argument(..., help="A scenario (file or shipped name) to fly, or a run record (.parquet) "
                                           "to replay."),
    mavlink: Optional[str] = typer.Option(None, "--mavlink", metavar="URL",
                                          help="Where to send, e.g. udpout:127.0.0.1:14550 (QGroundControl's port)."),
    policy: str = typer.Option("scripted", "--policy", help="With a scenario: " + POLICY_HELP),
    target: Optional[str] = typer.Option(None, "--target", help="With a scenario: override the target behaviour "
                                         "(as evaluate)."),
    backend: str = typer.Option("pointmass", "--backend", help="With a scenario: the UAVs' dynamics."),
    episodes: int = typer.Option(1, "--episodes", min=1, help="With a scenario: episodes to fly and stream."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, max=MAX_SEED, help="With a scenario: base seed."),
    speed: str = typer.Option("1.0", "--speed", metavar="1.0|max|FACTOR",
                              help="Pace: 1.0 real time, FACTOR times real time, max as fast as it goes."),
    rate_hz: float = typer.Option(10.0, "--rate-hz", min=1.0, max=50.0, help="State messages per second of "
                                                                             "simulated time."),
    tlog: Optional[Path] = typer.Option(None, "--tlog", help="Also write what was sent as a .tlog."),
    signing_key: Optional[Path] = typer.Option(None, "--signing-key", metavar="FILE",
                                               help="Sign every packet (MAVLink 2): 32 raw bytes, 64 hex digits or "
                                                    "a passphrase."),
    record: bool = typer.Option(False, "--record", help="With a scenario: write DIR/steps.parquet of what was "
                                                        "streamed."),
    out: Optional[str] = typer.Option(None, "--out", help="Folder for --record."),
    rrd: Optional[Path] = typer.Option(None, "--rrd", metavar="FILE", help="Also write a rerun recording."),
    allow_envelope: bool = typer.Option(False, "--allow-envelope-exceedance", help=ALLOW_ENVELOPE_HELP),
    aircraft: Optional[str] = typer.Option(None, "--aircraft", metavar="NAME|PATH", help=AIRCRAFT_HELP),
    spawn: bool = typer.Option(False, "--spawn", help="With --rrd: open the rerun viewer on it."),
) -> None:
    """Stream a run to a ground station as MAVLink 2: one system per vehicle (docs/mavlink.md)."""
    from harness.sinks.mavlink import StreamError, read_signing_key
    from harness.sinks.record import RecordError, read_record

    pace = _speed(speed)
    _check_rrd(rrd)
    if mavlink is None and tlog is None:
        fail("--mavlink: give where to send (e.g. udpout:127.0.0.1:14550), or --tlog FILE to only write the log")
    if record and out is None:
        fail("--record: writes DIR/steps.parquet; give --out DIR")
    if record and source.endswith(".parquet"):
        fail("--record: records what a scenario's episodes fly; the source is a record already")
    try:
        key = read_signing_key(signing_key) if signing_key is not None else None
        if mavlink is not None:
            from harness.sinks.mavlink import open_connection

            open_connection(mavlink, 255).close()  # the address is checked before anything flies
    except StreamError as error:
        fail(str(error))
    _check_output_file(tlog, "--tlog", "run.tlog")
    folder = _output_folder(out, ("steps.parquet",)) if out is not None else None
    if source.endswith(".parquet"):
        try:
            table, metadata = read_record(Path(source))
        except RecordError as error:
            fail(str(error))
        frame = table.to_pandas()
        chosen = sorted(frame["episode"].unique())
        source_episodes = ((frame[frame["episode"] == e], metadata) for e in chosen)
        total, flown = len(chosen), None
    else:
        check_backend(backend)
        check_episodes(episodes)
        loaded, bundle, _ = _matchup(_load_scenario(source, aircraft), policy, {}, target, None)
        _check_buildable(loaded, backend)
        if backend == "jsbsim":
            _check_envelope(loaded, allow_envelope)
        flown = []
        source_episodes = _fly_each(loaded, bundle, backend, episodes, loaded.seed if seed is None else seed, flown,
                                    rate_hz)
        total = episodes
    from harness.sinks.mavlink import stream_episodes

    try:
        with _progress(total, "streaming") as bar:
            counts = _fly(stream_episodes, source_episodes, mavlink, rate_hz, pace, tlog, key, progress=bar.update)
    except StreamError as error:
        fail(str(error))
    except KeyboardInterrupt:
        fail("interrupted; the stream stopped" + (f" ({tlog} holds what was sent)" if tlog else ""), code=130)
    if flown is not None:  # what was streamed, as one run record
        from harness.sinks.record import merge_tables

        table = merge_tables(flown)
        metadata = json.loads(table.schema.metadata[b"harness"])
        if folder is not None:
            from harness.sinks.record import write_table

            write_table(table, folder / "steps.parquet", policy=bundle.name)
    if rrd is not None:
        run_name = f"{metadata.get('scenario') or 'run'}/{metadata.get('backend') or 'record'}"
        _write_rrd(rrd, {run_name: (table, metadata)}, spawn)
    typer.echo(f"streamed {counts['episodes']} episodes ({counts['messages']} messages, "
               f"{counts['sim_time_s']:.1f} s simulated)" + (f" to {mavlink}" if mavlink else "")
               + (f"; wrote {tlog}" if tlog else ""))


def _fly_each(loaded, bundle, backend: str, episodes: int, seed: int, flown: list, rate_hz: float):
    """Each episode flown as it is wanted (its results and record do not depend on the batch), its
    record rows, metadata and the aircraft's sub-step states (JSBSim) yielded for the stream; the
    tables gathered in ``flown``."""
    from harness.dynamics import SubstepSampling, make_backend
    from harness.rollout.runner import run_episodes
    from harness.sinks.mavlink import SubstepFeed
    from harness.sinks.record import StepRecorder
    from harness.world.scenario import resolve_params

    fleet = make_backend(backend, resolve_params(loaded), 1, loaded)
    if isinstance(fleet, SubstepSampling):
        fleet.sample_substeps(rate_hz)
    for episode in range(episodes):
        recorder, feed = StepRecorder(), SubstepFeed()
        run_episodes(loaded, bundle, 1, seed=seed, backend=fleet, hooks=[recorder, feed], episode_ids=[episode])
        table = recorder.table()
        flown.append(table)
        yield table.to_pandas(), json.loads(table.schema.metadata[b"harness"]), feed.samples


@record_app.command("to-tlog")
def record_to_tlog(
    record: str = typer.Argument(..., help="A run record (steps.parquet)."),
    out: Path = typer.Option(..., "--out", help="The .tlog to write."),
    rate_hz: float = typer.Option(10.0, "--rate-hz", min=1.0, max=50.0, help="State messages per simulated second."),
    signing_key: Optional[Path] = typer.Option(None, "--signing-key", metavar="FILE", help="Sign the packets."),
) -> None:
    """The .tlog a stream of the record would write (ending now), without streaming."""
    from harness.atomic import atomic_path
    from harness.sinks.mavlink import StreamError, read_signing_key, record_duration_s, stream_record
    from harness.sinks.record import RecordError, read_record

    _check_output_file(out, "--out", "run.tlog")
    try:
        table, metadata = read_record(Path(record))
        key = read_signing_key(signing_key) if signing_key is not None else None
    except (RecordError, StreamError) as error:
        fail(str(error))
    start = time.time() - record_duration_s(table, rate_hz)  # real wall clock, never in the future
    try:
        with atomic_path(out) as tmp:
            counts = stream_record(table, metadata, None, rate_hz, None, tmp, key, wall_start_s=start)
    except KeyboardInterrupt:
        fail(f"interrupted; nothing written ({out} is as it was: the log is written whole or not at all)", code=130)
    typer.echo(f"wrote {out}: {counts['episodes']} episodes, {counts['messages']} messages")


@record_app.command("to-rrd")
def record_to_rrd(
    records: list[str] = typer.Argument(..., help="Run records (steps.parquet); several lie side by side."),
    out: Path = typer.Option(..., "--out", help="The .rrd to write."),
    episodes: int = typer.Option(20, "--episodes", min=1, help="Episodes of each record drawn (the first ones)."),
    spawn: bool = typer.Option(False, "--spawn", help="Open the rerun viewer on it."),
) -> None:
    """A rerun recording of run records (docs/rerun.md)."""
    from harness.sinks.record import RecordError, read_record

    _check_rrd(out)
    runs = {}
    for path in records:
        try:
            table, metadata = read_record(Path(path), first=episodes)  # only the episodes drawn
        except RecordError as error:
            fail(str(error))
        name = f"{metadata.get('scenario') or 'run'}/{metadata.get('backend') or 'record'}"
        while name in runs:
            name += "_"
        runs[name] = (table, metadata)
    _write_rrd(out, runs, spawn, episodes)
