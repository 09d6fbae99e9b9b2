"""Policies written in Python: ``--policy py:MODULE:ATTR``.

``MODULE`` is a path to a ``.py`` file (``py:./mine.py:make``; relative to the working directory,
made absolute before any worker starts) or a dotted module name that every worker can import
(installed, or on ``PYTHONPATH``). ``ATTR`` names a factory or class in it; the harness calls it
once per process with the scenario's resolved world parameters (``harness.world.scenario.WorldParams``:
``ay_max``, ``v_min``, ``dt``, ...) and the object it returns flies the three UAVs:

- ``act(observations) -> actions``: ``observations`` float32 ``(N, 3, 26)``, one row per running
  episode and one per UAV, in the scenario's observation layout; ``actions`` ``(N, 3, 2)`` in
  [-1, 1] (a_x / a_x_max, a_y / a_y_max);
- optionally ``reset(envs)``: called with the row indices (numpy int array) whose episodes have just
  started, before the first ``act`` that sees them (a stateful policy clears those rows);
- optionally ``act_target(observations) -> actions``: the target's actor, ``(N, 23) -> (N, 2)``; without
  it the target flies the scenario's ``target.behaviour`` or ``--target``;
- optionally ``name``: the policy's name in the run's records (default ``ATTR``).

At load the harness calls ``act`` once on one all-zero row (the protocol checked before anything
flies; every episode then starts with ``reset``), and it checks every action batch's shape and
finiteness (one-line errors naming the spec).
docs/policies.md has a complete example.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness.policies.errors import PolicyError

PREFIX = "py:"


def is_callable_spec(spec: object) -> bool:
    return isinstance(spec, str) and spec.startswith(PREFIX)


def _split(spec: str) -> tuple[str, str]:
    module, sep, attr = spec[len(PREFIX):].rpartition(":")
    if not sep or not module or not attr.isidentifier():
        raise PolicyError(f"--policy {spec}: expected py:MODULE:ATTR (a module name or a .py file, and the name "
                          "of a factory or class in it)")
    return module, attr


def absolute_spec(spec: str) -> str:
    """``spec`` with a ``.py`` file's path made absolute (workers need not share the working directory)."""
    if not is_callable_spec(spec):
        return spec
    module, attr = _split(spec)
    if module.endswith(".py"):
        module = str(Path(module).expanduser().resolve())
    return f"{PREFIX}{module}:{attr}"


def _import(spec: str, module: str):
    try:
        if module.endswith(".py"):
            path = Path(module).expanduser().resolve()
            if not path.is_file():
                raise PolicyError(f"--policy {spec}: no such file {path}")
            name = f"harness_user_policy_{abs(hash(str(path)))}"
            if name in sys.modules:
                return sys.modules[name]
            loader_spec = importlib.util.spec_from_file_location(name, path)
            mod = importlib.util.module_from_spec(loader_spec)
            sys.modules[name] = mod
            try:
                loader_spec.loader.exec_module(mod)
            except BaseException:
                sys.modules.pop(name, None)
                raise
            return mod
        return importlib.import_module(module)
    except PolicyError:
        raise
    except Exception as error:  # the user's module: whatever it raises while importing
        raise PolicyError(f"--policy {spec}: cannot import {module} here ({type(error).__name__}: "
                          f"{str(error).splitlines()[0] if str(error) else ''}); a worker imports it too, so it must "
                          "be a .py file at the same path or an installed module") from None


def _check(spec: str, what: str, actions: Any, shape: tuple) -> np.ndarray:
    try:
        out = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError):
        raise PolicyError(f"--policy {spec}: {what} returned {type(actions).__name__}, not an array of numbers") \
            from None
    if out.shape != shape:
        raise PolicyError(f"--policy {spec}: {what} returned shape {out.shape}; expected {shape}")
    if not np.isfinite(out).all():
        raise PolicyError(f"--policy {spec}: {what} returned NaN or infinite actions")
    return out


@dataclass
class CallablePursuers:
    """The user's object as the harness's pursuers (``act(obs_uav, world)``, ``reset(envs)``)."""

    spec: str
    policy: Any

    def act(self, obs_uav: np.ndarray, world: Any = None) -> np.ndarray:
        return _check(self.spec, "act", self.policy.act(obs_uav), obs_uav.shape[:2] + (2,))

    def reset(self, envs: np.ndarray) -> None:
        if hasattr(self.policy, "reset"):
            self.policy.reset(np.asarray(envs, dtype=np.int64))


@dataclass
class CallableTarget:
    spec: str
    policy: Any

    def act(self, obs_target: np.ndarray, world: Any = None) -> np.ndarray:
        return _check(self.spec, "act_target", self.policy.act_target(obs_target), (obs_target.shape[0], 2))


def load_callable(spec: str, params) -> tuple[str, CallablePursuers, CallableTarget | None]:
    """Import ``py:MODULE:ATTR``, call ``ATTR(params)`` and wrap what it returns (name, pursuers, target)."""
    from harness.world.rules import N_UAVS, uav_observation_layout

    module, attr = _split(spec)
    mod = _import(spec, module)
    if not hasattr(mod, attr):
        raise PolicyError(f"--policy {spec}: {module} has no attribute {attr!r}")
    try:
        policy = getattr(mod, attr)(params)
    except Exception as error:  # the user's factory
        raise PolicyError(f"--policy {spec}: {attr}(params) raised {type(error).__name__}: "
                          f"{str(error).splitlines()[0] if str(error) else ''}") from None
    if not callable(getattr(policy, "act", None)):
        raise PolicyError(f"--policy {spec}: {attr}(params) returned {type(policy).__name__}, which has no "
                          "act(observations) method")
    pursuers = CallablePursuers(spec, policy)
    size = sum(n for _, n in uav_observation_layout(params))
    pursuers.act(np.zeros((1, N_UAVS, size), dtype=np.float32))  # the protocol checked before anything flies
    target = CallableTarget(spec, policy) if callable(getattr(policy, "act_target", None)) else None
    name = getattr(policy, "name", None)
    return (name if isinstance(name, str) and name else attr), pursuers, target
