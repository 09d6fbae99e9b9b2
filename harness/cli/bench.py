"""``harness bench world | record | jsbsim | validate | learner | policy``: throughput figures."""

from __future__ import annotations

import json

import typer

from harness.cli.common import (
    MAX_SEED,
    _floats,
    _fly,
    _load_scenario,
    _matchup,
    _progress,
    bench_app,
    fail,
)


@bench_app.command("world")
def bench_world_cmd(
    scenario: str = typer.Option("level3", "--scenario", help="Scenario to step (default: level 3, 4 obstacles)."),
    batches: str = typer.Option("1,64,256,1024", "--batches"),
    seconds: float = typer.Option(1.0, "--seconds", min=0.05, help="Minimum time per batch size."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """Point-mass world env-steps/s on one core at several batch sizes."""
    from harness.bench import bench_world, one_core

    loaded = _load_scenario(scenario)
    batch_sizes = _floats(batches, "--batches")
    if any(b < 1 or b != int(b) or b > 100_000 for b in batch_sizes):
        fail(f"--batches: expected whole numbers from 1 to 100000, got {batches!r}")
    with one_core() as core:
        rows = bench_world(loaded, [int(b) for b in batch_sizes], min_seconds=seconds)
    report = {"benchmark": "world", "scenario": loaded.name, "core": core, "results": rows}
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"world ({loaded.name}, random actions, one core)")
    for row in rows:
        typer.echo(f"  batch {row['batch']:5d}: {row['env_steps_per_s']:10.0f} env-steps/s "
                   f"(mean episode {row['mean_episode_steps']:.0f} steps)")


@bench_app.command("record")
def bench_record_cmd(
    scenario: str = typer.Option("level3", "--scenario", help="Scenario flown by the scripted pursuers."),
    episodes: int = typer.Option(500, "--episodes", min=1, max=100_000, help="Episodes per round."),
    rounds: int = typer.Option(5, "--rounds", min=1, max=100),
    memory_sizes: str = typer.Option("2000,20000", "--memory-sizes", metavar="N1,N2",
                                     help="Record sizes (episodes) whose peak memory is measured ('' : none)."),
    policy: str = typer.Option("policies/maddpg-cl", "--policy", help="The policy the memory runs fly."),
    workers: int = typer.Option(2, "--workers", min=1, max=256, help="Workers of the memory runs."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """What --record costs: evaluate's point-mass loop with and without the run record (one core),
    and the peak memory of `evaluate --record` at two record sizes."""
    from harness.bench import bench_record, one_core, record_peak_memory

    loaded = _load_scenario(scenario)
    sizes = [int(v) for v in _floats(memory_sizes, "--memory-sizes", 1, 1_000_000)] if memory_sizes.strip() else []
    _matchup(loaded, policy, {}, None, None)  # a bad --policy fails before any work
    with one_core() as core:
        report = {"core": core, **bench_record(loaded, episodes, rounds)}
    if sizes:
        rows = record_peak_memory(scenario, policy, sizes, workers=workers)
        report["memory"] = rows
        report["memory_growth"] = rows[-1]["peak_rss_mb"] / rows[0]["peak_rss_mb"]  # flat: about 1
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"record ({report['scenario']}, {episodes} episodes x {rounds} rounds, one core): "
               f"{report['episodes_per_s']:.1f} episodes/s plain, {report['recorded_episodes_per_s']:.1f} recorded; "
               f"recording_overhead {report['recording_overhead'] * 100:.1f} %")
    for row in report.get("memory", []):
        typer.echo(f"  evaluate --record --workers {workers}, {row['episodes']:7d} episodes: peak "
                   f"{row['peak_rss_mb']:7.0f} MB resident ({row['record_mb']:.0f} MB record, {row['wall_s']:.0f} s)")
    if "memory_growth" in report:
        typer.echo(f"  memory_growth {report['memory_growth']:.2f} (peak at {sizes[-1]} / at {sizes[0]} episodes)")


@bench_app.command("jsbsim")
def bench_jsbsim_cmd(
    scenario: str = typer.Option("level1", "--scenario", help="Scenario flown by the scripted pursuers."),
    envs: int = typer.Option(48, "--envs", min=1,
                             help="Environments per batch (3 aircraft each; 48: evaluate's batch on jsbsim)."),
    seconds: float = typer.Option(3.0, "--seconds", min=0.2, help="Minimum time for the backend run."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """JSBSim backend aircraft-steps/s (autopilot, world, metrics) against bare run() of the airframe."""
    from harness.bench import bench_jsbsim, one_core

    loaded = _load_scenario(scenario)
    with one_core() as core:
        report = {"benchmark": "jsbsim", "core": core, **_fly(bench_jsbsim, loaded, envs, seconds)}
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"jsbsim ({report['scenario']}, {report['rate_hz']} Hz, {report['episodes']} episodes, one core)")
    typer.echo(f"  backend:  {report['aircraft_steps_per_s']:10.0f} aircraft-steps/s (autopilot, world, metrics)")
    typer.echo(f"  bare run: {report['bare_run_steps_per_s']:10.0f} steps/s (same airframe, no autopilot)")
    typer.echo(f"  engaged:  {report['engaged_run_steps_per_s']:10.0f} steps/s (run() alone, autopilot engaged: "
               f"{report['engaged_ratio_vs_bare_run']:.2f} of bare)")
    typer.echo(f"  ratio_vs_bare_run {report['ratio_vs_bare_run']:.2f}")
    split = report["time_split"]
    typer.echo("  time split: " + ", ".join(f"{name} {share * 100:.0f} %" for name, share in split.items()))


@bench_app.command("validate")
def bench_validate_cmd(
    policy: str = typer.Option("policies/maddpg-cl", "--policy", help="'scripted' or a policy folder."),
    episodes: int = typer.Option(200, "--episodes", min=1, help="Episodes per level (the protocol has 1000)."),
    seed: int = typer.Option(1_000_000, "--seed", min=0, max=MAX_SEED, help="Base seed of every level."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """The paper's protocol (levels 0-3) on JSBSim with 1 and 2 workers: episodes/s, speed-up, projected time."""
    from harness.bench import bench_validate

    _matchup(_load_scenario("level0"), policy, {}, None, None)  # a bad --policy fails before any flying
    with _progress(episodes * 4 * 2, "bench validate") as bar:
        report = {"benchmark": "validate", **_fly(bench_validate, policy, episodes, seed, progress=bar.update)}
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"paper protocol on JSBSim ({report['policy']}, levels 0-3, {episodes} episodes each, "
               f"{report['cores']} cores)")
    for row in report["runs"]:
        rates = ", ".join(f"L{r['level']} {r['success@10'] * 100:.0f} %" for r in row["levels"])
        typer.echo(f"  {row['workers']} worker(s): {row['episodes_per_s']:6.2f} episodes/s; 4 x 1000 episodes in "
                   f"{row['projected_protocol_s'] / 60:5.1f} min (success@10 {rates})")
    if "speedup_2_vs_1" in report:
        typer.echo(f"  speedup_2_vs_1 {report['speedup_2_vs_1']:.2f}")


@bench_app.command("learner")
def bench_learner_cmd(
    seconds: float = typer.Option(4.0, "--seconds", min=0.2, help="Time per learner (split in two rounds)."),
    threads: int = typer.Option(2, "--threads", min=1),
    independent: bool = typer.Option(False, "--independent-actors", help="Three pursuer actors, not one shared."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """MADDPG updates/s: the batched learner against a plain per-agent implementation, in one run."""
    from harness.bench import bench_learner

    report = bench_learner(seconds, threads=threads, shared_pursuer_actor=not independent)
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"learner (batch {report['batch_size']}, {threads} threads): batched {report['updates_per_s']:.1f} "
               f"updates/s, naive {report['naive_updates_per_s']:.1f} updates/s, "
               f"speedup_vs_naive {report['speedup_vs_naive']:.2f}")


@bench_app.command("policy")
def bench_policy_cmd(
    policy: str = typer.Option("policies/maddpg-cl", "--policy", help="A safetensors policy folder."),
    scenario: str = typer.Option("level2", "--scenario", help="Scenario the three kinds fly."),
    episodes: int = typer.Option(200, "--episodes", min=1, max=100_000, help="Episodes each kind flies."),
    seed: int = typer.Option(2_000_000, "--seed", min=0, max=MAX_SEED, help="Base seed of the episodes."),
    batches: str = typer.Option("1,256", "--batches", help="Batch sizes the cost of a decision is timed at."),
    seconds: float = typer.Option(1.0, "--seconds", min=0.01, help="Minimum time per kind and batch size."),
    as_json: bool = typer.Option(False, "--json"),
) -> None:
    """One policy as its numpy MLP, as ONNX (onnxruntime) and as a torch callable (py:): the cost of a
    decision on one core, the action differences, and the outcomes on the same episodes."""
    from harness.bench import bench_policy
    from harness.policies.actors import PolicyError

    sizes = _floats(batches, "--batches")
    if any(b < 1 or b != int(b) or b > 100_000 for b in sizes):
        fail(f"--batches: expected whole numbers from 1 to 100000, got {batches!r}")
    try:
        report = bench_policy(policy, _load_scenario(scenario), episodes, seed, [int(b) for b in sizes], seconds)
    except PolicyError as error:
        fail(str(error))
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    typer.echo(f"policy {policy} on {report['scenario']}, {episodes} episodes from seed {seed}; one core")
    for row in report["kinds"]:
        cost = ", ".join(f"batch {b}: {us:.2f} us ({row['cost_vs_numpy'][b]:.2f} x numpy)"
                         for b, us in row["us_per_decision"].items())
        typer.echo(f"  {row['kind']:5s}: {cost}; max |action - numpy| {row['max_action_difference']:.1e}; "
                   f"success@10 {100 * row['success']['success@10']:.1f} %; "
                   f"{len(row['episodes_differing'])} episodes differ from numpy")
