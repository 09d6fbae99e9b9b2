"""Cross-play: every pursuers against every target on the same episodes (``harness crossplay``).
Each cell is a matchup (``harness.rollout.matchup``) flown as a run (``harness.rollout.runs``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Optional, Sequence

from harness.rollout.matchup import Matchup, MatchupError, build_matchup, parse_scripted_settings
from harness.world.scenario import Scenario

CROSSPLAY_BEHAVIOURS = ("stationary", "evader")


def crossplay_cells(pursuers: Sequence[str], targets: Sequence[str]) -> list[list[Optional[tuple]]]:
    """(policy, scripted settings, target behaviour, target folder) per pair: rows of ``pursuers``
    ('scripted', 'scripted:KEY=VALUE,...', a folder, a .onnx file or py:MODULE:ATTR) by columns of
    ``targets`` (stationary, evader, own, or a folder whose learned target flies). None where a
    scripted row meets 'own'."""
    rows = []
    for spec in pursuers:
        name, _, assignments = spec.partition(":")
        if name == "scripted":
            rows.append(("scripted", parse_scripted_settings([a for a in assignments.split(",") if a],
                                                             option="--pursuers")))
        elif assignments and not Path(spec).exists() and name != "py":  # py:MODULE:ATTR holds colons itself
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
