"""Where an airframe is: a shipped name or a path to any JSBSim aircraft folder.

An aircraft is named everywhere (the scenario key ``jsbsim.aircraft``, ``--aircraft``) either by
the name of a folder under the project's ``aircraft/`` (``aerosonde-uav``) or by a path to a folder
``.../NAME`` holding ``NAME.xml``: absolute, or relative (to the scenario file's folder for a
scenario key, to the working directory for an option). A reference is a path when it holds a path
separator or starts with ``.`` or ``~``; anything else is a shipped name.

A flyable folder is self-contained: ``NAME.xml``, the files it names, ``Engines/`` and ``Systems/``
(what ``harness aircraft prepare`` writes). A stock folder inside a JSBSim root (``ROOT/aircraft/NAME``
with ``ROOT/engine`` and ``ROOT/systems`` beside it) is read with that root's engines and systems;
``prepare`` turns it into a flyable folder.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

from harness.errors import InputError
from harness.paths import data_dir


class AircraftError(InputError):
    """An airframe folder that JSBSim cannot load (one-line message naming the folder or file)."""


AircraftRef = Union[str, Path]


def is_path(reference: AircraftRef) -> bool:
    """Whether ``reference`` names a folder by path (rather than a shipped airframe by name)."""
    text = str(reference)
    return isinstance(reference, Path) or os.sep in text or "/" in text or text.startswith((".", "~"))


def aircraft_folder(reference: AircraftRef, base: Optional[Path] = None) -> Path:
    """The absolute folder of the airframe ``reference`` (a shipped name or a path; a relative path
    is taken from ``base``, default the working directory).

    Raises
    ------
    AircraftError
        No such airframe: a shipped name that is not under ``aircraft/``, or a folder without its
        ``NAME.xml`` (one line naming what is missing).
    """
    text = str(reference).strip()
    if text in ("", ".", ".."):
        raise AircraftError(f"aircraft {text!r}: give a shipped name or a path to an aircraft folder")
    if is_path(reference):
        folder = Path(text).expanduser()
        if not folder.is_absolute():
            folder = (Path(base) if base is not None else Path.cwd()) / folder
        folder = folder.resolve()
        if not folder.is_dir():
            raise AircraftError(f"aircraft {text!r}: no such folder {folder}")
        if not (folder / f"{folder.name}.xml").is_file():
            raise AircraftError(f"aircraft {text!r}: no {folder.name}.xml in {folder} (an aircraft folder holds "
                                "NAME.xml named after the folder)")
        return folder
    shipped = data_dir("aircraft")
    folder = shipped / text
    if not (folder / f"{text}.xml").is_file():
        names = ", ".join(sorted(p.name for p in shipped.iterdir() if (p / f"{p.name}.xml").is_file()))
        raise AircraftError(f"aircraft {text!r}: no shipped airframe of that name (shipped: {names}; a folder "
                            "elsewhere is named by its path, e.g. ./NAME)")
    return folder.resolve()


def folder_name(reference: AircraftRef) -> str:
    """The folder (and model) name of an airframe reference: a shipped name itself, a path's last part."""
    return Path(str(reference).strip()).expanduser().name if is_path(reference) else str(reference).strip()


def is_shipped(folder: Path) -> bool:
    """Whether ``folder`` is one of the project's own airframes (the only folders the harness writes
    into; a folder it was pointed at by path is read, never written)."""
    try:
        return Path(folder).resolve().parent == data_dir("aircraft").resolve()
    except FileNotFoundError:
        return False


@dataclass(frozen=True)
class JSBSimPaths:
    """What ``FGFDMExec`` needs to load a folder: the aircraft path (the folder's parent), the model
    name (the folder's), and where its engines and systems files are."""

    aircraft_path: Path
    name: str
    engine_path: Path
    systems_path: Path


def jsbsim_paths(folder: Path) -> JSBSimPaths:
    """The paths to load ``folder`` with: its own ``Engines/`` and ``Systems/`` when it has them
    (a flyable folder), else those of the JSBSim root it sits in (``ROOT/engine``, ``ROOT/systems``)."""
    folder = Path(folder)
    root = folder.parent.parent
    engines = folder / "Engines"
    if not engines.is_dir() and (root / "engine").is_dir():
        engines = root / "engine"
    systems = folder / "Systems"
    if not systems.is_dir() and (root / "systems").is_dir():
        systems = root / "systems"
    return JSBSimPaths(folder.parent, folder.name, engines, systems)
