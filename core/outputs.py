"""Output files and folders named by the user, checked before any work starts.

A command that writes (plots, reports, datasets, a SQLite storage) first asks
:func:`check_output_path`: a path whose folder cannot be made (a file in the way, no write
permission) is an :class:`~core.errors.InputError` of one line, raised before anything is computed
or created. :func:`ensure_folder` then makes the folder (the same error if the file system refuses
after all, e.g. a read-only mount).

The command line declares its output options as :class:`OutputOption` records (one per option that
names a file or folder to write); the CLI checks every one of them before the command starts, so no
command can forget the check.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from core.errors import InputError


def _blocker(path: Path) -> Path:
    """The nearest existing ancestor of ``path`` (``path`` itself if it exists)."""
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output_path(path, element: str, kind: str = "folder") -> Path:
    """Refuse an output ``path`` (``kind`` "folder" or "file") that cannot be created; nothing is made."""
    p = Path(path).expanduser()
    if kind == "folder" and p.exists() and not p.is_dir():
        raise InputError(element, "must be a folder (or a path where one can be made)", str(path),
                         "it is an existing file: choose another path")
    if kind == "file" and p.is_dir():
        raise InputError(element, "must be a file path", str(path), "it is a folder: add a file name")
    if kind == "file" and p.exists() and not os.access(p, os.W_OK):
        raise InputError(element, "must be a file you can write to", str(path),
                         "it exists and is read-only: choose another path or fix its permissions")
    start = p if kind == "folder" else p.parent
    existing = _blocker(start.absolute())
    if not existing.is_dir():
        raise InputError(element, "must be a path whose folders can be created", str(path),
                         f"'{existing}' is a file, not a folder: choose another path")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(element, "must be in a folder you can write to", str(path),
                         f"'{existing}' is not writable: choose another path or fix its permissions")
    return p


def ensure_folder(path, element: str) -> Path:
    """Make the folder ``path`` (and its parents) after :func:`check_output_path`."""
    p = check_output_path(path, element)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(element, "must be a folder that can be created", str(path),
                         f"the system refused ({exc.strerror}): choose another path") from None
    return p


@dataclass(frozen=True)
class OutputOption:
    """A command-line option naming an output: ``dest`` in the parsed arguments, ``flag`` as the user
    typed it (named in messages), ``kind`` "folder" or "file", ``suffix`` the file suffix required
    (e.g. ".toml"), or None."""

    dest: str
    flag: str
    kind: str = "folder"
    suffix: str | None = None

    def check(self, value) -> None:
        """Refuse ``value`` (None: the option was not given) before any work; nothing is created."""
        if value is None:
            return
        if self.suffix and Path(value).suffix.lower() != self.suffix:
            raise InputError(self.flag, f"must be a {self.suffix} file", str(value),
                             f"write e.g. {self.flag} {Path(value).stem or 'name'}{self.suffix}")
        check_output_path(value, self.flag, self.kind)
