"""Training curves like the paper's Figure 9: reward and success per curriculum level."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

LEVEL_COLOURS = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a")


def rolling(values: np.ndarray, window: int) -> np.ndarray:
    if len(values) == 0:
        return values
    window = max(1, min(window, len(values)))
    kernel = np.ones(window) / window
    padded = np.concatenate((np.full(window - 1, values[0]), values))
    return np.convolve(padded, kernel, mode="valid")


def plot_training(run_dir: Path, out: Path | None = None, window: int = 200) -> Path:
    """Write ``training.png`` from ``episodes.csv``: rolling reward and success, one colour per level."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    with open(run_dir / "episodes.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    out = out or run_dir / "training.png"
    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    if rows:
        episode = np.array([int(r["episode"]) for r in rows])
        level = np.array([int(r["level"]) for r in rows])
        reward = rolling(np.array([float(r["reward_pursuers"]) for r in rows]), window)
        target = rolling(np.array([float(r["reward_target"]) for r in rows]), window)
        success = rolling(np.array([float(r["success"]) for r in rows]), window)
        for lv in np.unique(level):
            sel = level == lv
            colour = LEVEL_COLOURS[int(lv) % len(LEVEL_COLOURS)]
            ax_r.plot(episode[sel], reward[sel], color=colour, label=f"level {lv} pursuers")
            ax_r.plot(episode[sel], target[sel], color=colour, alpha=0.4, linestyle="--")
            ax_s.plot(episode[sel], 100 * success[sel], color=colour, label=f"level {lv}")
            ax_s.axvline(episode[sel][0], color="0.8", linewidth=0.8)
    ax_r.set_ylabel(f"episode reward ({window}-ep mean)\nsolid: pursuers, dashed: target")
    ax_s.set_ylabel(f"success@K (%) ({window}-ep mean)")
    ax_s.set_xlabel("training episode")
    ax_s.set_ylim(0, 100)
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
    ax_s.legend(loc="lower right", fontsize=8)
    fig.suptitle(f"MADDPG + curriculum: {run_dir.name}")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
