"""Writing results so that a reader never sees half a file, and a run's files appear together.

Every output of the harness goes through here: results, run records, configs, cards. Files get
the usual permissions (0644 less the umask), not the 0600 of a bare ``mkstemp``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Iterator, Optional


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def fsync_path(path: Path) -> None:
    """Flush a file's (or a folder's entries') data to the disk: a rename is durable only after the
    data it moves and the folder that records it are."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; moved onto ``path`` when the block ends without error.

    The folder is created if needed. On error the temporary file is removed and ``path`` is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o666 & ~_umask())
        fsync_path(tmp_path)  # the data on disk before the name points at it
        os.replace(tmp_path, path)
        fsync_path(path.parent)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def null_if_not_finite(data):
    """``data`` with every NaN or infinite float replaced by None, recursively (dicts, lists, tuples):
    in the public JSON outputs a quantity that does not exist (a step that never reaches 90 %, no
    steady turn at a speed) is null."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {key: null_if_not_finite(value) for key, value in data.items()}
    if isinstance(data, (list, tuple)):
        return [null_if_not_finite(value) for value in data]
    return data


def write_json(path: Path, data) -> None:
    """Strict JSON (no NaN or infinity: ``ValueError``), indented, atomically."""
    write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def check_output_folder(folder: Path, option: str = "--out") -> Path:
    """Refuse, before any work is done, a folder the results could not be written to.

    Returns the folder, created if missing. Raises ``ValueError`` with a one-line message naming
    ``option``: an empty path, an existing file, or a folder that cannot be written.
    """
    if str(folder) == "":
        raise ValueError(f"{option}: empty path")
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{option}: {folder} exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".write-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as error:
        raise ValueError(f"{option}: {folder} cannot be written ({error.strerror or error})") from None
    return folder


@contextlib.contextmanager
def staged_folder(folder: Path) -> Iterator[Path]:
    """A fresh staging folder beside ``folder`` to fill; it replaces ``folder`` as a whole when the
    block ends without error (the old one is moved aside first, then removed). On error the staging
    folder is removed and ``folder`` is untouched. Between the two renames only ``folder.old`` exists:
    readers find the current one with :func:`current_folder`."""
    import shutil

    folder = Path(folder)
    staging = folder.with_name(folder.name + ".tmp")
    old = folder.with_name(folder.name + ".old")
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    for item in staging.rglob("*"):
        if item.is_file():
            fsync_path(item)
    fsync_path(staging)
    if folder.exists():  # else a crash mid-swap left folder.old the current one: it stays until replaced
        shutil.rmtree(old, ignore_errors=True)
        os.replace(folder, old)
    os.replace(staging, folder)
    fsync_path(folder.parent)
    shutil.rmtree(old, ignore_errors=True)


def current_folder(folder: Path) -> Optional[Path]:
    """The folder :func:`staged_folder` last completed: ``folder``, or ``folder.old`` when a crash fell
    between its two renames (the staging folder is never trusted); None when neither exists."""
    folder = Path(folder)
    for candidate in (folder, folder.with_name(folder.name + ".old")):
        if candidate.is_dir():
            return candidate
    return None
