"""Robustness sweeps: one scenario key varied over values, success@1/5/10 with Wilson intervals per
value (``harness sweep``; ``harness validate --sweep``)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from harness.analysis.metrics import SUCCESS_KS


def parse_vary(text: str) -> tuple[str, list]:
    """'KEY=V1,V2,...' -> (dotted key, values as YAML scalars: numbers stay numbers)."""
    import yaml

    key, sep, values = text.partition("=")
    if not sep or not key.strip() or not values.strip():
        raise ValueError(f"--vary: expected KEY=V1,V2,... (a dotted scenario key), got {text!r}")
    return key.strip(), [yaml.safe_load(v) for v in values.split(",") if v.strip()]


def varied(base, key: str, value):
    """The scenario ``base`` with its dotted ``key`` set to ``value``, validated (ScenarioError names the
    key when it does not exist or the value does not fit)."""
    from harness.world.scenario import load_scenario

    data = base.model_dump(exclude_none=True)
    node = data
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            from harness.world.scenario import ScenarioError

            raise ScenarioError(f"--vary {key}: {part} is not a section")
    node[parts[-1]] = value
    data["name"] = base.name
    return load_scenario(data)


NO_EFFECT = ("seed", "name", "description")  # a sweep flies its own seeds; names change no episode


def varied_all(base, key: str, values: Sequence) -> list:
    """:func:`varied` for every value, refusing a sweep that would fly identical rows: a key that
    changes no episode (``NO_EFFECT``) or two values that give the same scenario (``ScenarioError``
    naming the key and values)."""
    from harness.world.scenario import ScenarioError

    if key in NO_EFFECT:
        raise ScenarioError(f"--vary {key}: changes no episode (a sweep flies the same seeds at every value); "
                            "vary a key under params, jsbsim, target, ...")
    scenarios, seen = [], {}
    for value in values:
        scenario = varied(base, key, value)
        fingerprint = scenario.model_dump_json(exclude={"name", "description"})
        if fingerprint in seen:
            raise ScenarioError(f"--vary {key}: values {seen[fingerprint]!r} and {value!r} give the same scenario")
        seen[fingerprint] = value
        scenarios.append(scenario)
    return scenarios


def sweep(base, policy: str, key: str, values: Sequence, episodes: int, seed: int, backend: str,
          progress=None, workers: int = 1, target_from: Optional[str] = None) -> dict:
    """Fly ``episodes`` episodes (the same seeds) of ``policy`` ('scripted' or a folder) at each value
    of ``key``, the values' shards together on ``workers`` processes (against ``target_from``'s learned
    target when given); the sweep.json content."""
    from harness.analysis.metrics import summarise
    from harness.rollout.runs import RunRequest, RunSpec, fly_runs

    scenarios = [varied(base, key, value) for value in values]  # every value checked before any flies
    start = time.perf_counter()
    outcomes = fly_runs([RunRequest(RunSpec(scenario, policy, backend, seed, target_from=target_from), episodes)
                         for scenario in scenarios],
                        workers=workers, progress=progress)
    wall = time.perf_counter() - start
    rows = []
    for value, outcome in zip(values, outcomes):
        if outcome.errors:
            from harness.rollout.runs import RunError

            raise RunError(f"--vary {key}={value}: {len(outcome.errors[0]['episodes'])} episodes failed twice "
                           f"({outcome.errors[0]['error']})")
        summary = summarise(outcome.results, wall)
        rows.append({"value": value, **{f"success@{k}": summary[f"success@{k}"] for k in SUCCESS_KS},
                     "failure_causes": summary["failure_causes"]})
    return {"scenario": base.name, "backend": backend, "key": key, "values": list(values), "episodes": episodes,
            "seed": seed, "results": rows}


def plot_sweep(result: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    labels = [str(v) for v in result["values"]]
    x = np.arange(len(labels))
    for k in SUCCESS_KS:
        rates = [r[f"success@{k}"] for r in result["results"]]
        mid = np.array([r["rate"] for r in rates]) * 100
        err = np.array([[r["rate"] - r["ci_low"], r["ci_high"] - r["rate"]] for r in rates]).T * 100
        ax.errorbar(x, mid, yerr=err, marker="o", capsize=3, label=f"success@{k}")
    ax.set_xticks(x, labels)
    ax.set_xlabel(result["key"])
    ax.set_ylabel("% (Wilson 95 %)")
    ax.set_ylim(0, 105)
    ax.set_title(f"{result['scenario']} on {result['backend']}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
