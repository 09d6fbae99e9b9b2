"""The ``harness`` command line: one module per command group, each command a thin shell over a
function of the package (``harness.analysis.validate.validate``, ``harness.rollout.runs.fly_run``, ...)."""

from __future__ import annotations

from harness.cli import (  # noqa: F401  (registers the commands)
    aircraft,
    analysis,
    bench,
    policy,
    run,
    scenario,
    stream,
    train,
    validate,
)
from harness.cli.common import app, fail, parse_teacher_settings

__all__ = ["app", "fail", "main", "parse_teacher_settings"]


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt  # SIGTERM stops a command the way Ctrl-C does: it says what was kept


def main() -> None:
    """The ``harness`` entry point: SIGTERM handled as Ctrl-C, then the app."""
    import signal

    signal.signal(signal.SIGTERM, _terminate)
    app()
