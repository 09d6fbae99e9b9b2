"""Who flies against whom: the pursuers and target of an evaluation, and cross-play tables.

``harness evaluate`` pairs one policy's pursuers with a target (its own learned one, a scripted
behaviour, or another folder's learned target); ``harness crossplay`` flies every pursuers against
every target on the same episodes. Errors are :class:`MatchupError` with a one-line message naming
the command-line option at fault (the CLI prints it and exits 2).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence, get_args

from harness.policies.actors import (
    PolicyBundle,
    PolicyError,
    ScriptedPursuers,
    load_policy,
    scripted_pursuer_settings,
    target_policy,
)
from harness.world.scenario import Scenario, TargetSpec, resolve_params

CROSSPLAY_BEHAVIOURS = ("stationary", "evader")


class MatchupError(ValueError):
    """A pairing that cannot fly; the message is one line naming the option."""


@dataclass
class Matchup:
    scenario: Scenario  # with the target behaviour flown
    bundle: PolicyBundle  # the pursuers, and the target's actor when it is learned
    target_policy: Optional[str] = None  # the card name of the folder whose learned target flies


def parse_scripted_settings(assignments: Sequence[str], option: str = "--teacher") -> dict:
    """The scripted pursuers' settings: the defaults, with each ``KEY=VALUE`` applied."""
    settings = scripted_pursuer_settings()
    defaults = dict(settings)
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
                donor = load_policy(target_from, scenario)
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


def crossplay_cells(pursuers: Sequence[str], targets: Sequence[str]) -> list[list[Optional[tuple]]]:
    """(policy, scripted settings, target behaviour, target folder) per pair: rows of ``pursuers``
    ('scripted', 'scripted:KEY=VALUE,...' or a folder) by columns of ``targets`` (stationary,
    evader, own, or a folder whose learned target flies). None where a scripted row meets 'own'."""
    rows = []
    for spec in pursuers:
        name, _, assignments = spec.partition(":")
        if name == "scripted":
            rows.append(("scripted", parse_scripted_settings([a for a in assignments.split(",") if a],
                                                             option="--pursuers")))
        elif assignments and not Path(spec).exists():
            raise MatchupError(f"--pursuers: {spec!r}: settings after ':' belong to 'scripted' only")
        else:
            rows.append((spec, {}))
    cells: list[list[Optional[tuple]]] = []
    for policy, settings in rows:
        cells.append([])
        for column in targets:
            if column == "own" and policy == "scripted":
                cells[-1].append(None)  # the scripted pursuers have no target of their own
                continue
            target = "learned" if column == "own" else column if column in CROSSPLAY_BEHAVIOURS else None
            target_from = None if column == "own" or column in CROSSPLAY_BEHAVIOURS else column
            cells[-1].append((policy, settings, target, target_from))
    return cells


def crossplay_matchups(base: Scenario, pursuers: Sequence[str], targets: Sequence[str]
                       ) -> list[list[Optional[Matchup]]]:
    """Every pair of :func:`crossplay_cells` set up before any flies (a bad last column fails at once)."""
    return [[None if cell is None else build_matchup(base, *cell, options=("--pursuers", "--targets", "--targets"))
             for cell in row] for row in crossplay_cells(pursuers, targets)]


def fly_crossplay(base: Scenario, pursuers: Sequence[str], targets: Sequence[str],
                  matchups: list[list[Optional[Matchup]]], episodes: int, seed: int, backend: str = "pointmass",
                  batch: Optional[int] = None, progress: Optional[Callable[[int], None]] = None,
                  workers: int = 1) -> dict:
    """Fly every pair on the same ``episodes`` from ``seed`` (all pairs' shards together on
    ``workers`` processes); the ``crossplay.json`` report."""
    from harness.analysis.metrics import summarise
    from harness.rollout.runs import RunError, RunRequest, RunSpec, fly_runs

    specs = crossplay_cells(pursuers, targets)
    flat = [(r, c) for r, row in enumerate(specs) for c, cell in enumerate(row) if cell is not None]
    start = time.perf_counter()
    outcomes = fly_runs([RunRequest(RunSpec(base, specs[r][c][0], backend, seed, specs[r][c][1], specs[r][c][2],
                                            specs[r][c][3], batch), episodes) for r, c in flat],
                        workers=workers, progress=progress)
    wall = time.perf_counter() - start
    flown = dict(zip(flat, outcomes))
    cells: list[list[Optional[dict]]] = []
    for r, (row_spec, row) in enumerate(zip(pursuers, matchups)):
        cells.append([])
        for c, (column, matchup) in enumerate(zip(targets, row)):
            if matchup is None:
                cells[-1].append(None)
                continue
            outcome = flown[r, c]
            if outcome.errors:
                raise RunError(f"{row_spec} against {column}: {len(outcome.errors[0]['episodes'])} episodes failed "
                               f"twice ({outcome.errors[0]['error']})")
            summary = summarise(outcome.results, wall)
            cells[-1].append({"pursuers": row_spec, "target": column, "policy": matchup.bundle.name,
                              "target_behaviour": matchup.scenario.target.behaviour,
                              "target_policy": matchup.target_policy, **summary})
    return {"scenario": base.name, "preset": base.preset, "level": base.level, "backend": backend,
            "seed": seed, "episodes": episodes, "capture_steps": base.capture_steps,
            "pursuers": list(pursuers), "targets": list(targets),
            "success@10": [[None if c is None else c["success@10"]["rate"] for c in row] for row in cells],
            "cells": cells}


def crossplay_table(report: dict) -> str:
    """Markdown: success@10 (%) and, in brackets, the target's mean speed per pursuers (rows) and target (columns)."""
    def cell(entry: Optional[dict]) -> str:
        if entry is None:
            return ""
        return f"{entry['success@10']['rate'] * 100:.1f} ({entry['mean_target_speed']:.1f} m/s)"

    header = ["pursuers \\ target", *report["targets"]]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for spec, row in zip(report["pursuers"], report["cells"]):
        lines.append("| " + " | ".join([spec, *(cell(c) for c in row)]) + " |")
    lines.append(f"\nsuccess@10 (%) and the target's mean speed; {report['scenario']}, {report['episodes']} "
                 f"episodes per pair from seed {report['seed']}, {report['backend']}")
    return "\n".join(lines) + "\n"
