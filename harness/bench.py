"""Throughput benchmarks (``harness bench ...``). Figures, never assertions: tests do not time."""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path
from typing import Callable, Iterator, Optional, Sequence

import numpy as np

from harness.analysis.metrics import SUCCESS_KS
from harness.world.scenario import Scenario


@contextlib.contextmanager
def one_core() -> Iterator[int | None]:
    """Run the block on a single CPU so that figures mean 'one core'; yields the core used (None where
    affinity is not supported). The process's affinity is restored afterwards, so a benchmark leaves
    the process (a test session, say) as it found it."""
    try:
        before = os.sched_getaffinity(0)
    except (AttributeError, OSError):
        yield None
        return
    core = min(before)
    try:
        os.sched_setaffinity(0, {core})
    except OSError:
        yield None
        return
    try:
        yield core
    finally:
        os.sched_setaffinity(0, before)


class RandomActions:
    """Uniform actions in [-1, 1] from one generator: the load of ``bench world`` (pursuers or target)."""

    def __init__(self, shape_tail: tuple[int, ...], seed: int) -> None:
        self.shape_tail, self.rng = shape_tail, np.random.default_rng(seed)

    def act(self, obs: np.ndarray, world=None) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, size=(len(obs), *self.shape_tail))


def bench_world(scenario: Scenario, batches: Sequence[int] = (1, 64, 256, 1024), min_seconds: float = 1.0,
                seed: int = 0) -> list[dict]:
    """Env-steps/s of the point-mass world at each batch size, random actions, through the episode runner.

    Counts every env step (observations, lasers, collisions, capture and rewards included; the
    resets of finished episodes and the per-episode results too). Random actions crash often, so
    episodes are shorter than a trained policy's and resets weigh more: ``mean_episode_steps`` says
    how much. A short round sizes one timed run of about ``min_seconds``, so the run's tail (the
    last episodes finishing while the rest of the batch idles) weighs as little as it does in a long
    evaluation.
    """
    from harness.policies.actors import PolicyBundle
    from harness.rollout.runner import run_episodes

    target = scenario.model_copy(update={"target": scenario.target.model_copy(update={"behaviour": "learned"})})
    rows = []
    for batch in batches:
        bundle = PolicyBundle("random", RandomActions((3, 2), seed), RandomActions((2,), seed + 1))
        start = time.perf_counter()
        sizing = run_episodes(target, bundle, 2 * batch, seed=seed, batch=batch)
        rate = len(sizing) / (time.perf_counter() - start)
        count = max(int(rate * min_seconds), 2 * batch)
        start = time.perf_counter()
        records = run_episodes(target, bundle, count, seed=seed + len(sizing), batch=batch)
        elapsed = time.perf_counter() - start
        steps, episodes = sum(r["steps"] for r in records), len(records)
        rows.append({"batch": batch, "env_steps_per_s": steps / elapsed, "env_steps": steps,
                     "seconds": elapsed, "mean_episode_steps": steps / max(episodes, 1)})
    return rows


def bench_record(scenario: Scenario, episodes: int = 500, rounds: int = 5, seed: int = 0) -> dict:
    """What the run record costs: ``harness evaluate``'s point-mass loop (scripted pursuers) with and
    without the recorder hook, the Parquet file written, in alternating rounds of one run (the
    fastest round of each counts). ``recording_overhead`` = 1 - recorded rate / plain rate."""
    import tempfile
    from pathlib import Path

    from harness.policies.actors import load_policy
    from harness.rollout.runner import run_episodes
    from harness.sinks.record import StepRecorder

    bundle = load_policy("scripted", scenario)
    times = {"plain": [], "recorded": []}
    with tempfile.TemporaryDirectory(prefix="harness-bench-") as tmp:
        for _ in range(rounds):
            for name in ("plain", "recorded"):
                start = time.perf_counter()
                if name == "plain":
                    run_episodes(scenario, bundle, episodes, seed=seed)
                else:
                    recorder = StepRecorder()
                    run_episodes(scenario, bundle, episodes, seed=seed, hooks=[recorder])
                    recorder.write(Path(tmp) / "steps.parquet")
                times[name].append(time.perf_counter() - start)
    plain, recorded = episodes / min(times["plain"]), episodes / min(times["recorded"])
    return {"benchmark": "record", "scenario": scenario.name, "episodes": episodes, "rounds": rounds,
            "episodes_per_s": plain, "recorded_episodes_per_s": recorded, "recording_overhead": 1.0 - recorded / plain}


_PEAK = """
import resource, subprocess, sys
subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def record_peak_memory(scenario: str, policy: str, sizes: Sequence[int], workers: int = 2, seed: int = 0) -> list[dict]:
    """Peak resident memory of ``harness evaluate SCENARIO --policy P --episodes N --record --workers W``
    at each N of ``sizes``: the largest process of the run (its own or a worker), measured by the
    kernel (``ru_maxrss`` of a fresh parent per run), with the run's wall time."""
    import subprocess
    import sys
    import tempfile

    rows = []
    for n in sizes:
        with tempfile.TemporaryDirectory(prefix="harness-bench-") as tmp:
            command = [sys.executable, "-m", "harness.cli", "evaluate", scenario, "--policy", policy, "--episodes",
                       str(n), "--seed", str(seed), "--record", "--workers", str(workers), "--out", f"{tmp}/run"]
            start = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", _PEAK, *command], check=True, capture_output=True, text=True)
            wall = time.perf_counter() - start
            size = (Path(tmp) / "run" / "steps.parquet").stat().st_size
        rows.append({"episodes": n, "peak_rss_mb": int(out.stdout.split()[-1]) / 1024.0, "wall_s": wall,
                     "record_mb": size / 2**20})
    return rows


# --------------------------------------------------------------------------------------------------
# Learner: the batched MADDPG update against the plain per-agent one (harness.train.reference)
# --------------------------------------------------------------------------------------------------

def bench_learner(min_seconds: float = 3.0, threads: int = 2, shared_pursuer_actor: bool = True) -> dict:
    """Updates/s of the batched learner and of the naive one, same config and batches, in one run."""
    import torch

    from harness.train.maddpg import MADDPG, MADDPGConfig
    from harness.train.reference import NaiveMADDPG, random_batch

    torch.set_num_threads(threads)
    config = MADDPGConfig(shared_pursuer_actor=shared_pursuer_actor)
    gen = torch.Generator().manual_seed(0)
    batched = MADDPG((26, 23), config, seed=0)
    naive = NaiveMADDPG(batched)
    batches = [random_batch(batched, config.batch_size, gen) for _ in range(16)]
    rates = {}
    for name, learner in (("naive", naive), ("batched", batched), ("naive_again", naive), ("batched_again", batched)):
        for b in batches[:3]:
            learner.update(b)  # warm-up
        count, start = 0, time.perf_counter()
        while time.perf_counter() - start < min_seconds / 2:
            learner.update(batches[count % len(batches)])
            count += 1
        rates[name] = count / (time.perf_counter() - start)
    naive_rate = max(rates["naive"], rates["naive_again"])
    batched_rate = max(rates["batched"], rates["batched_again"])
    return {"benchmark": "learner", "batch_size": config.batch_size, "threads": threads,
            "shared_pursuer_actor": shared_pursuer_actor, "updates_per_s": batched_rate,
            "naive_updates_per_s": naive_rate, "speedup_vs_naive": batched_rate / naive_rate}


def _bare_airframe_copy(aircraft: str, tmp: str) -> str:
    """A copy of the airframe whose autopilot files declare only the properties the FCS reads: the
    airframe as it would fly with no autopilot at all."""
    import shutil
    from pathlib import Path

    from harness.paths import data_dir

    target = Path(tmp) / aircraft
    shutil.copytree(data_dir("aircraft") / aircraft, target)
    declared = "".join(f"  <property value=\"0\"> {name} </property>\n" for name in
                       ("ap/engage", "ap/aileron-servo", "ap/elevator-servo", "ap/rudder-servo", "ap/throttle-servo"))
    (target / "Systems" / "autopilot.xml").write_text(f'<?xml version="1.0"?>\n<system name="autopilot">\n{declared}'
                                                      "</system>\n")
    (target / "Systems" / "autopilot-gains.xml").write_text('<?xml version="1.0"?>\n<system name="autopilot-gains"/>\n')
    return tmp


def bench_jsbsim(scenario: Scenario, n_envs: int = 48, min_seconds: float = 3.0, seed: int = 0,
                 rounds: int = 5) -> dict:
    """Aircraft-steps/s of the JSBSim backend against bare ``run()`` of the same airframe, one run.

    Backend: the scripted pursuers fly ``scenario`` through the world with one JSBSim fleet of
    ``n_envs`` x 3 aircraft (48 environments: the batch ``harness evaluate`` flies JSBSim in; the
    autopilot system engaged, commands written and state read back every decision step,
    observations, lasers, collisions, rewards, episode records, and each aircraft's start included:
    its first FDM load, the resets and the trim), ``4 n_envs`` episodes at a time.
    Aircraft-steps are JSBSim frames times aircraft flown.
    Bare: one aircraft of the same airframe without its autopilot, trimmed, ``run()`` in a loop.
    Engaged: the shipped airframe with its autopilot engaged, ``run()`` in a loop (the C++ cost of
    the control laws alone). ``ratio_vs_bare_run`` = backend / bare.

    The three are measured in ``rounds`` alternating rounds of at least ``min_seconds / rounds`` of
    backend each (one call of ``4 n_envs`` episodes at least; the first round includes the fleet's
    FDM loads), and the fastest round of each counts: a shared machine's speed drifts between
    seconds (by up to half on the 2-core machine), and both sides of the ratio see the same drift.
    """
    import tempfile

    from harness.airframe.model import load_aircraft, trim
    from harness.dynamics.jsbsim_fleet import JSBSimFleet
    from harness.policies.actors import load_policy
    from harness.rollout.runner import run_episodes
    from harness.world.scenario import resolve_params

    bundle = load_policy("scripted", scenario)
    settings = scenario.jsbsim
    dt = 1.0 / settings.rate_hz

    def loop_fdm(root, engage: bool):
        fdm = load_aircraft(settings.aircraft, dt=dt, root=root)
        trim(fdm, 25.0, altitude=scenario.home.altitude_m, aircraft=settings.aircraft)
        fdm["ap/speed-cmd-mps"], fdm["ap/altitude-cmd-m"] = 25.0, scenario.home.altitude_m
        fdm["ap/engage"] = 1 if engage else 0
        return fdm

    def loop_rate(fdm, frames: int) -> float:
        run = fdm.run
        t0 = time.perf_counter()
        for _ in range(frames):
            run()
        return frames / (time.perf_counter() - t0)

    fleet = JSBSimFleet(resolve_params(scenario), n_envs, settings, scenario.home)
    batch_episodes = n_envs * 4
    flown_steps, episodes, backend_rates, bare_rates, engaged_rates = 0, 0, [], [], []
    with tempfile.TemporaryDirectory(prefix="harness-bench-") as tmp:
        bare_fdm = loop_fdm(_bare_airframe_copy(settings.aircraft, tmp), engage=False)
        engaged_fdm = loop_fdm(None, engage=True)
        for _ in range(max(1, rounds)):
            steps, start = 0, time.perf_counter()
            while time.perf_counter() - start < min_seconds / max(1, rounds) or steps == 0:
                records = run_episodes(scenario, bundle, batch_episodes, seed=seed + episodes, backend=fleet,
                                       batch=n_envs)
                steps += sum(r["steps"] for r in records)
                episodes += len(records)
            elapsed = time.perf_counter() - start
            flown_steps += steps
            backend_rates.append(steps * 3 * fleet.frames / elapsed)
            frames = max(int(backend_rates[-1] * elapsed / 4), 20000)
            bare_rates.append(loop_rate(bare_fdm, frames))
            engaged_rates.append(loop_rate(engaged_fdm, frames))
    fleet.close()  # the time split's fleet flies these aircraft, as the next shard of a run would
    split = _jsbsim_time_split(scenario, bundle, n_envs, batch_episodes, seed)
    backend_rate, bare_rate, engaged_rate = max(backend_rates), max(bare_rates), max(engaged_rates)
    return {"scenario": scenario.name, "rate_hz": settings.rate_hz, "n_envs": n_envs, "episodes": episodes,
            "rounds": len(backend_rates), "decision_steps": flown_steps,
            "aircraft_steps": flown_steps * 3 * fleet.frames,
            "aircraft_steps_per_s": backend_rate, "bare_run_steps_per_s": bare_rate,
            "engaged_run_steps_per_s": engaged_rate, "ratio_vs_bare_run": backend_rate / bare_rate,
            "engaged_ratio_vs_bare_run": engaged_rate / bare_rate, "time_split": split}


def _jsbsim_time_split(scenario: Scenario, bundle, n_envs: int, episodes: int, seed: int) -> dict:
    """Where the backend's time goes, as fractions of a second pass over the same episodes with
    timers on: ``run`` (JSBSim's C++ step, autopilot included), ``load`` (an aircraft's first FDM),
    ``reset`` (the FDM reset for each later flight), ``trim`` (the level trims, once per condition),
    ``preroll`` (the rest of an aircraft's start), ``aircraft_python`` (commands written, state
    read and converted, upset checks) and ``world`` (everything else: policy, observations, lasers,
    collisions, rewards, the runner, and the timers' own cost). The fleet takes the aircraft the
    backend run left (``JSBSimFleet.close``), as a run's next shard does: ``load`` is then ~0."""
    from harness.dynamics import jsbsim_fleet
    from harness.dynamics.jsbsim_fleet import JSBSimFleet
    from harness.rollout.runner import run_episodes
    from harness.world.scenario import resolve_params

    spent = dict.fromkeys(("run", "load", "fresh", "trim", "start", "aircraft_python"), 0.0)

    def timed(function, key):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                spent[key] += time.perf_counter() - t0
        return wrapper

    fleet = JSBSimFleet(resolve_params(scenario), n_envs, scenario.jsbsim, scenario.home)
    wrapped = {"run": ("advance",), "start": ("start",), "fresh": ("_fresh_fdm",),
               "aircraft_python": ("command_speed", "values", "kinematics", "upset")}
    crafts = [craft for row in fleet.aircraft for craft in row]
    for craft in crafts:
        for key, names in wrapped.items():
            for name in names:
                setattr(craft, name, timed(getattr(craft, name), key))  # an instance attribute over the method
    saved = jsbsim_fleet.load_aircraft, jsbsim_fleet.level_trim
    jsbsim_fleet.load_aircraft = timed(saved[0], "load")
    jsbsim_fleet.level_trim = timed(saved[1], "trim")
    try:
        t0 = time.perf_counter()
        for k in range(0, episodes, n_envs * 4):
            run_episodes(scenario, bundle, n_envs * 4, seed=seed + k, backend=fleet, batch=n_envs)
        total = time.perf_counter() - t0
    finally:
        jsbsim_fleet.load_aircraft, jsbsim_fleet.level_trim = saved
        for craft in crafts:  # the aircraft go on to other fleets without the timers
            for names in wrapped.values():
                for name in names:
                    del craft.__dict__[name]
        fleet.close()
    parts = {"run": spent["run"], "load": spent["load"], "reset": spent["fresh"] - spent["load"], "trim": spent["trim"],
             "preroll": spent["start"] - spent["fresh"] - spent["trim"], "aircraft_python": spent["aircraft_python"]}
    parts["world"] = total - sum(parts.values())
    return {name: value / total for name, value in parts.items()}


def bench_validate(policy: str, episodes: int = 200, seed: int = 1_000_000, levels: Sequence[int] = (0, 1, 2, 3),
                   workers: Sequence[int] = (1, 2), protocol_episodes: int = 1000,
                   progress: Optional[Callable[[int], None]] = None) -> dict:
    """The paper's protocol on JSBSim (``levels``, ``episodes`` each, success@1/5/10 from one run)
    with each number of ``workers``, in one run: episodes/s, the speed-up of the last over the first,
    and the projected wall time of the full protocol (``protocol_episodes`` per level).

    Each worker setting flies the same episodes (the success figures must agree: checked); the
    workers of a setting start once for all its levels, and their start-up is in the time.
    """
    from harness.analysis.metrics import summarise
    from harness.rollout.parallel import WorkerPool
    from harness.rollout.runs import RunRequest, RunSpec, fly_runs
    from harness.world.scenario import load_scenario

    rows = []
    for n in workers:
        start = time.perf_counter()
        levels_out = []
        requests = [RunRequest(RunSpec(load_scenario(f"level{level}"), policy, "jsbsim", seed), episodes)
                    for level in levels]
        with WorkerPool(n) if n > 1 else contextlib.nullcontext():
            outcomes = fly_runs(requests, workers=n, progress=progress)  # the levels' shards in one queue
        for level, outcome in zip(levels, outcomes):
            if outcome.errors:
                raise RuntimeError(f"level{level}: {outcome.errors[0]['error']}")
            summary = summarise(outcome.results, 0.0)
            levels_out.append({"level": level, **{f"success@{k}": summary[f"success@{k}"]["rate"]
                                                  for k in SUCCESS_KS}})
        wall = time.perf_counter() - start
        rate = episodes * len(levels) / wall
        rows.append({"workers": n, "wall_s": wall, "episodes_per_s": rate, "levels": levels_out,
                     "projected_protocol_s": protocol_episodes * len(levels) / rate})
    if any(row["levels"] != rows[0]["levels"] for row in rows):
        raise RuntimeError("the worker settings disagree on the success figures: results depend on the workers")
    report = {"policy": policy, "backend": "jsbsim", "levels": list(levels), "episodes_per_level": episodes,
              "seed": seed, "protocol_episodes_per_level": protocol_episodes, "cores": default_cores(),
              "runs": rows}
    by_workers = {row["workers"]: row for row in rows}
    if 1 in by_workers and 2 in by_workers:
        report["speedup_2_vs_1"] = by_workers[2]["episodes_per_s"] / by_workers[1]["episodes_per_s"]
    return report


def default_cores() -> int:
    from harness.rollout.parallel import default_workers

    return default_workers()


POLICY_KINDS = ("numpy", "onnx", "torch")


class _Observations:
    """A hook keeping the observations of the first ``limit`` steps of a run (for action comparisons)."""

    def __init__(self, limit: int) -> None:
        self.limit, self.uav, self.target = limit, [], []

    def on_reset(self, world, envs) -> None:
        pass

    def on_step(self, world, result) -> None:
        if len(self.uav) < self.limit:
            self.uav.append(np.array(result.obs_uav, dtype=np.float32))
            self.target.append(np.array(result.obs_target, dtype=np.float32))

    def on_episode_end(self, world, env, episode) -> None:
        pass


def bench_policy(policy: str, scenario: Scenario, episodes: int = 200, seed: int = 2_000_000,
                 batches: Sequence[int] = (1, 256), min_seconds: float = 1.0) -> dict:
    """One safetensors policy flown three ways: its numpy MLP, its ONNX export (onnxruntime) and a torch
    callable (``py:``, ``harness.policies.export.torch_folder_policy``). Per kind: the cost of one
    decision (one UAV's action, one core) at each batch size; the largest action difference from the
    numpy MLP on the observations the numpy policy met in the first 50 steps of the run; and the
    run's success rates and the episodes whose outcome or length differ from the numpy run's."""
    import tempfile

    from harness.analysis.metrics import summarise
    from harness.paths import data_dir
    from harness.policies.actors import load_policy, with_policy_observation
    from harness.policies.export import export_onnx
    from harness.rollout.runner import run_episodes

    source = Path(policy) if Path(policy).is_dir() else data_dir("policies") / policy
    with tempfile.TemporaryDirectory(prefix="harness-bench-policy-") as tmp:
        export_onnx(source, Path(tmp) / "onnx")
        module = Path(tmp) / "torch_policy.py"
        module.write_text("from harness.policies.export import torch_folder_policy\n"
                          f"make = torch_folder_policy({str(source.resolve())!r})\n")
        specs = {"numpy": str(source), "onnx": str(Path(tmp) / "onnx"), "torch": f"py:{module}:make"}
        scenario = with_policy_observation(scenario, source)  # the three serve the folder's layout
        bundles = {kind: load_policy(spec, scenario) for kind, spec in specs.items()}
        seen = _Observations(50)
        runs = {"numpy": run_episodes(scenario, bundles["numpy"], episodes, seed=seed, hooks=[seen])}
        obs_uav, obs_target = np.concatenate(seen.uav), np.concatenate(seen.target)
        for kind in ("onnx", "torch"):
            runs[kind] = run_episodes(scenario, bundles[kind], episodes, seed=seed)
        rows = []
        with one_core():
            for kind, bundle in bundles.items():
                costs = {}
                for batch in batches:
                    x = np.ascontiguousarray(np.resize(obs_uav, (batch, *obs_uav.shape[1:])))
                    bundle.pursuers.act(x)  # warm-up
                    count, start = 0, time.perf_counter()
                    while time.perf_counter() - start < min_seconds:
                        bundle.pursuers.act(x)
                        count += 1
                    costs[str(batch)] = (time.perf_counter() - start) / count / (batch * x.shape[1]) * 1e6
                reference_uav = bundles["numpy"].pursuers.act(obs_uav)
                differs = [a["episode"] for a, b in zip(runs["numpy"], runs[kind])
                           if (a["outcome"], a["steps"], a["longest_capture_run"])
                           != (b["outcome"], b["steps"], b["longest_capture_run"])]
                row = {"kind": kind,
                       "us_per_decision": costs,
                       "max_action_difference": float(np.abs(bundle.pursuers.act(obs_uav) - reference_uav).max()),
                       "observations_compared": int(len(obs_uav) * obs_uav.shape[1]),
                       "success": {f"success@{k}": summarise(runs[kind], 0.0)[f"success@{k}"]["rate"]
                                   for k in SUCCESS_KS},
                       "episodes_differing": differs}
                if bundle.target is not None and bundles["numpy"].target is not None:
                    row["max_target_action_difference"] = float(np.abs(
                        bundle.target.act(obs_target) - bundles["numpy"].target.act(obs_target)).max())
                rows.append(row)
    numpy_cost = rows[0]["us_per_decision"]
    for row in rows:
        row["cost_vs_numpy"] = {b: row["us_per_decision"][b] / numpy_cost[b] for b in numpy_cost}
    return {"benchmark": "policy", "policy": policy, "scenario": scenario.name, "episodes": episodes, "seed": seed,
            "kinds": rows}
