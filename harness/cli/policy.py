"""``harness policy info | check | export-onnx``: what a policy folder holds, whether it flies a scenario, and
its actors as ONNX."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from harness.cli.common import fail, policy_app


@policy_app.command("info")
def policy_info(folder: Path = typer.Argument(..., help="Policy folder.")) -> None:
    """Print a policy's card."""
    from harness.policies.actors import PolicyError, read_card

    try:
        read_card(folder)
    except PolicyError as error:
        fail(str(error))
    typer.echo((folder / "card.yaml").read_text(encoding="utf-8").rstrip())


@policy_app.command("check")
def policy_check(
    policy: str = typer.Argument(..., help="A policy folder (safetensors or ONNX actors), a .onnx file or "
                                           "py:MODULE:ATTR."),
    scenario: str = typer.Option("level1", "--scenario", help="The scenario whose observation it must fit."),
) -> None:
    """Load a policy as every command that flies does, with every check, and say what flies each agent."""
    from harness.cli.common import _load_scenario
    from harness.policies.actors import (
        LearnedPursuers,
        LearnedTarget,
        MLPActor,
        PolicyError,
        load_policy,
        with_policy_observation,
    )

    loaded = with_policy_observation(_load_scenario(scenario), policy)  # as the flying commands do
    try:
        bundle = load_policy(policy, loaded)
    except PolicyError as error:
        fail(str(error))

    def describe(actor) -> str:
        if isinstance(actor, MLPActor):
            features = f", features {actor.features['name']}" if actor.features else ""
            return (f"numpy MLP {actor.layers}, {actor.hidden_activation} hidden, {actor.output_activation} "
                    f"output{features}")
        return f"{type(actor).__name__} {getattr(actor, 'path', getattr(actor, 'spec', ''))}".rstrip()

    observed = loaded.params.observation
    typer.echo(f"{bundle.name}: fits {loaded.name}" + (f" (observation {observed})" if observed else ""))
    pursuers = bundle.pursuers
    if isinstance(pursuers, LearnedPursuers):
        for index, actor in enumerate(pursuers.actors):
            typer.echo(f"  uav_{index}: {describe(actor)}")
    else:
        typer.echo(f"  pursuers: {describe(pursuers)}")
    target = bundle.target
    if target is None:
        typer.echo("  target: none (the scenario's target.behaviour or --target flies it)")
    else:
        typer.echo(f"  target: {describe(target.actor if isinstance(target, LearnedTarget) else target)}")


@policy_app.command("export-onnx")
def policy_export_onnx(
    folder: Path = typer.Argument(..., help="Policy folder."),
    out: Optional[Path] = typer.Option(None, "--out", help="Output folder (default: the policy folder)."),
) -> None:
    """Write each actor of a policy as an ONNX model (input: observation, output: action in [-1, 1])."""
    from harness.policies.actors import PolicyError
    from harness.policies.export import export_onnx

    try:
        written = export_onnx(folder, out or folder)
    except PolicyError as error:
        fail(str(error))
    for path in written:
        typer.echo(f"wrote {path}")
