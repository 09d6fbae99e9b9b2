"""Curriculum scheduler: levels 0-3 (Table 3), promotion on a sliding-window success rate.

Two promotion rules (``CurriculumConfig.rule``), both requiring the success rate over the last
``window`` episodes to reach ``threshold`` (the paper gives neither; they are configuration):

- ``paper`` (the default; Algorithm 1's dual condition): at least 2 x ``window`` episodes in the
  level and, when ``run_steps_min`` is set, at least that many env steps in the run so far. The
  paper's step threshold (2 x the replay buffer's 10^6) is not applied by default: the paper's own
  run left level 0 after 4,150 episodes of at most 100 steps (merged_history.xlsx), at most 415,000
  steps, so no reading of it (steps in the level or cumulative) was binding there
  (docs/training.md, "Departures"); ``run_steps_min = 2_000_000`` applies it as printed;
- ``project`` (the earlier rule): at least ``min_episodes`` episodes and ``min_steps`` env steps in
  the level.

A level that is not mastered after ``max_episodes`` is left anyway only when ``max_episodes`` > 0
(0, the default: never, as in Algorithm 1); the history records which promotions were forced.
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass, field


@dataclass
class CurriculumConfig:
    levels: tuple[int, ...] = (0, 1, 2, 3)
    window: int = 300
    threshold: float = 0.8
    min_episodes: int = 1000
    min_steps: int = 50_000
    max_episodes: int = 0  # forced promotion after this many episodes in a level (0: never, Algorithm 1)
    rule: str = "paper"  # Algorithm 1's 2 x window episodes in the level (and run_steps_min), or "project"
    buffer_size: int = 1_000_000  # the replay buffer's capacity (Table 2); Algorithm 1's step threshold is twice it
    run_steps_min: int = 0  # the paper rule's env steps over the run (0: not applied; 2 x buffer_size: as printed)

    def to_dict(self) -> dict:
        data = asdict(self)
        data["levels"] = list(self.levels)
        return data


@dataclass
class Curriculum:
    config: CurriculumConfig = field(default_factory=CurriculumConfig)
    index: int = 0
    episodes_in_level: int = 0
    steps_in_level: int = 0
    recent: deque = field(default_factory=deque)
    history: list = field(default_factory=list)  # [(level, episodes, steps, forced)] of finished levels

    def __post_init__(self) -> None:
        if self.config.rule not in ("project", "paper"):
            raise ValueError(f"curriculum rule {self.config.rule!r}: expected 'project' or 'paper'")

    @property
    def run_steps(self) -> int:
        """Env steps of the whole run so far (every level)."""
        return sum(h[2] for h in self.history) + self.steps_in_level

    @property
    def level(self) -> int:
        return self.config.levels[self.index]

    @property
    def final(self) -> bool:
        return self.index == len(self.config.levels) - 1

    @property
    def success_rate(self) -> float:
        return sum(self.recent) / len(self.recent) if self.recent else 0.0

    def record(self, successes: list[bool], steps: int) -> bool:
        """Count finished episodes and env steps; returns True when the level was just promoted."""
        self.steps_in_level += steps
        for success in successes:
            self.episodes_in_level += 1
            self.recent.append(bool(success))
            while len(self.recent) > self.config.window:
                self.recent.popleft()
        cfg = self.config
        if cfg.rule == "paper":
            enough = self.episodes_in_level >= 2 * cfg.window and self.run_steps >= cfg.run_steps_min
        else:
            enough = self.episodes_in_level >= cfg.min_episodes and self.steps_in_level >= cfg.min_steps
        mastered = enough and len(self.recent) >= cfg.window and self.success_rate >= cfg.threshold
        forced = cfg.max_episodes > 0 and self.episodes_in_level >= cfg.max_episodes
        ready = not self.final and (mastered or forced)
        if ready:
            self.history.append((self.level, self.episodes_in_level, self.steps_in_level, not mastered))
            self.index += 1
            self.episodes_in_level = self.steps_in_level = 0
            self.recent.clear()
        return ready

    def state(self) -> dict:
        return {"index": self.index, "episodes_in_level": self.episodes_in_level,
                "steps_in_level": self.steps_in_level, "recent": list(self.recent),
                "history": [list(h) for h in self.history]}

    def load_state(self, state: dict) -> None:
        self.index = state["index"]
        self.episodes_in_level = state["episodes_in_level"]
        self.steps_in_level = state["steps_in_level"]
        self.recent = deque(bool(x) for x in state["recent"])
        self.history = [tuple(h) for h in state["history"]]


def curriculum_config(promotion: str = "paper", max_level_episodes: int = 0, buffer_size: int = 1_000_000,
                      paper_step_threshold: bool = False) -> CurriculumConfig:
    """The curriculum ``harness train`` builds from its options: ``promotion`` (``paper`` or
    ``project``), ``max_level_episodes`` (forced promotion after that many episodes in a level; 0:
    never), and, for the paper rule, Algorithm 1's step threshold as printed (2 x ``buffer_size``
    env steps over the run) when ``paper_step_threshold``."""
    run_steps = 2 * buffer_size if paper_step_threshold else 0
    return CurriculumConfig(rule=promotion, max_episodes=max_level_episodes, buffer_size=buffer_size,
                            run_steps_min=run_steps)
