"""Where the shipped data folders (scenarios/, policies/, aircraft/) are.

From a checkout they sit beside ``harness/``; a wheel built from the checkout carries them inside
the package as ``harness/data/<name>`` (see ``[tool.hatch.build.targets.wheel.force-include]``).
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
DATA_FOLDERS = ("scenarios", "policies", "aircraft")


def data_dir(name: str) -> Path:
    """The shipped folder ``name``: the checkout's if running from one, else the installed copy."""
    if name not in DATA_FOLDERS:
        raise ValueError(f"unknown data folder {name!r}; expected one of {DATA_FOLDERS}")
    checkout = PACKAGE_DIR.parent / name
    if checkout.is_dir() and (PACKAGE_DIR.parent / "pyproject.toml").is_file():
        return checkout
    installed = PACKAGE_DIR / "data" / name
    if installed.is_dir():
        return installed
    raise FileNotFoundError(f"shipped folder {name!r} not found beside {PACKAGE_DIR} nor inside it")
