"""Who flies against whom: the pursuers and target of an evaluation, and cross-play tables.

``harness evaluate`` pairs one policy's pursuers with a target (its own learned one, a scripted
behaviour, or another folder's learned target); ``harness crossplay`` flies every pursuers against
every target on the same episodes. Errors are :class:`MatchupError` with a one-line message naming
the command-line option at fault (the CLI prints it and exits 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence, get_args

from harness.errors import InputError
from harness.policies.actors import (
    PolicyBundle,
    PolicyError,
    ScriptedPursuers,
    load_policy,
    scripted_pursuer_settings,
    target_policy,
    with_policy_observation,
)
from harness.world.scenario import Scenario, TargetSpec, resolve_params


class MatchupError(InputError):
    """A pairing that cannot fly; the message is one line naming the option."""


@dataclass
class Matchup:
    scenario: Scenario  # with the target behaviour flown
    bundle: PolicyBundle  # the pursuers, and the target's actor when it is learned
    target_policy: Optional[str] = None  # the card name of the folder whose learned target flies


def parse_scripted_settings(assignments: Sequence[str], option: str = "--teacher",
                            base: Optional[dict] = None) -> dict:
    """The scripted pursuers' settings: ``base`` (default: their defaults), with each ``KEY=VALUE`` applied."""
    settings = dict(base) if base is not None else scripted_pursuer_settings()
    defaults = scripted_pursuer_settings()
    for assignment in assignments:
        key, sep, text = assignment.partition("=")
        if not sep or key not in settings:
            raise MatchupError(f"{option}: expected KEY=VALUE with KEY one of {', '.join(settings)}; "
                               f"got {assignment!r}")
        optional = defaults[key] is None  # None means "derived" (orbit_radius) or "off" (chase_speed)
        if optional and text.strip().lower() == "none":
            settings[key] = None
            continue
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not math.isfinite(value) or value <= 0.0:
            raise MatchupError(f"{option}: {key} must be a positive number{' or none' if optional else ''}; "
                               f"got {text!r}")
        settings[key] = value
    return settings


def load_target_donor(folder: str, scenario: Scenario) -> PolicyBundle:
    """The policy folder ``folder`` loaded for its learned target: the observation layout is each agent's
    own, so the folder loads with its own pursuers' layout (its card's) and only its target's layout is
    checked against the scenario's (a transfer policy's pursuers observe paper+actuator, and its
    target the same as a paper-layout policy's)."""
    from harness.policies.actors import expected_layouts

    own = scenario.model_copy(update={"params": scenario.params.model_copy(update={"observation": None})})
    own = with_policy_observation(own, folder)
    donor = load_policy(folder, own)
    theirs, ours = expected_layouts(resolve_params(own))["target"], expected_layouts(resolve_params(scenario))["target"]
    if theirs != ours:
        raise PolicyError(f"{folder}: observation.target: its target observes {theirs}, the scenario gives {ours}")
    return donor


def build_matchup(scenario: Scenario, policy: str, settings: dict, target: Optional[str] = None,
                  target_from: Optional[str] = None,
                  options: tuple[str, str, str] = ("", "--target", "--target-policy")) -> Matchup:
    """``policy`` ('scripted', flown with ``settings``, or a folder) as the pursuers, the target per
    ``target`` (a behaviour) or ``target_from`` (another folder's learned target). ``options`` name
    the pursuers', the target's and the target folder's options as the calling command spells them."""
    pursuers_option, target_option, folder_option = options
    if target_from is not None:
        if target not in (None, "learned"):
            raise MatchupError(f"{folder_option}: flies the learned target of {target_from}; it cannot be combined "
                               f"with {target_option} {target}")
        target = "learned"
    if target is not None:
        behaviours = get_args(TargetSpec.model_fields["behaviour"].annotation)
        if target not in behaviours:
            raise MatchupError(f"{target_option}: unknown behaviour {target!r}; available: {', '.join(behaviours)}")
        scenario = scenario.model_copy(update={"target": scenario.target.model_copy(update={"behaviour": target})})
    scenario = with_policy_observation(scenario, policy)
    donor_name = None
    try:
        try:
            bundle = load_policy(policy, scenario)
        except PolicyError as error:
            raise PolicyError(f"{pursuers_option}: {error}" if pursuers_option else str(error)) from None
        if target_from is not None:
            if target_from == "scripted":
                raise PolicyError(f"{folder_option}: 'scripted' has no learned target; use {target_option} evader")
            try:
                donor = load_target_donor(target_from, scenario)
            except PolicyError as error:
                raise PolicyError(f"{folder_option}: {error}") from None
            if donor.target is None:
                raise PolicyError(f"{folder_option}: policy {donor.name!r} ({target_from}) has no target actor")
            bundle.target, donor_name = donor.target, donor.name
        target_policy(scenario, bundle)
    except PolicyError as error:
        raise MatchupError(str(error)) from None
    if policy == "scripted":  # the defaults, or the settings given
        bundle.pursuers = ScriptedPursuers(resolve_params(scenario), **settings)
    return Matchup(scenario, bundle, donor_name)
