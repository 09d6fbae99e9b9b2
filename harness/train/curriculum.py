"""Curriculum scheduler: levels 0-3 (Table 3), promotion on a sliding-window success rate.

Two promotion rules (``CurriculumConfig.rule``), both requiring the success rate over the last
``window`` episodes to reach ``threshold`` (the paper gives neither; they are configuration):

- ``project`` (the trainer's default): at least ``min_episodes`` episodes and ``min_steps`` env
  steps in the level;
- ``paper`` (Algorithm 1's dual condition as written): at least 2 x ``window`` episodes in the
  level, and at least 2 x ``buffer_size`` env steps in the run so far (the replay buffer filled
  twice over).

A level that is not mastered after ``max_episodes`` is left anyway (0: never), so that a run with a
fixed time budget reaches the last level; the history records which promotions were forced.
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
    max_episodes: int = 6000
    rule: str = "project"  # or "paper": Algorithm 1's 2 x window episodes and 2 x buffer_size run steps
    buffer_size: int = 1_000_000  # the replay buffer's capacity (Table 2), for the paper's rule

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
            enough = self.episodes_in_level >= 2 * cfg.window and self.run_steps >= 2 * cfg.buffer_size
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
