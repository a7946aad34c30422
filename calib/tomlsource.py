"""Reading TOML files people edit, with errors that point to the line.

:mod:`tomllib` gives no line numbers, so :class:`SourceMap` scans the text once for table headers
(``[a.b]``, ``[[a]]`` counted per occurrence) and ``key = value`` lines, and answers
``where("targets", 2, "value") -> "targets/x.toml:31"``. It falls back to the closest enclosing
table it found, then to the file alone.
"""
from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from core.errors import InputError
from core.units import registry

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r'^\s*("[^"]+"|[A-Za-z0-9_\-]+(?:\s*\.\s*[A-Za-z0-9_\-"]+)*)\s*=')


def _split_key(key: str) -> tuple[str, ...]:
    return tuple(part.strip().strip('"') for part in key.split("."))


@dataclass(frozen=True)
class SourceMap:
    """Line numbers of the keys of one TOML file (1-based)."""

    path: str
    lines: dict

    @classmethod
    def from_text(cls, text: str, path: str) -> "SourceMap":
        lines: dict[tuple, int] = {}
        counters: dict[tuple, int] = {}
        prefix: tuple = ()
        for number, line in enumerate(text.splitlines(), start=1):
            header = _HEADER.match(line)
            if header:
                name = _split_key(header.group(2))
                if header.group(1) == "[[":
                    index = counters.get(name, -1) + 1
                    counters[name] = index
                    prefix = name + (index,)
                else:
                    prefix = name
                lines.setdefault(prefix, number)
                continue
            key = _KEY.match(line)
            if key:
                lines.setdefault(prefix + _split_key(key.group(1)), number)
        return cls(path, lines)

    def where(self, *keys) -> str:
        """``file:line`` of the deepest known prefix of ``keys``."""
        keys = tuple(keys)
        while keys:
            if keys in self.lines:
                return f"{self.path}:{self.lines[keys]}"
            keys = keys[:-1]
        return self.path


def read_toml(path) -> tuple[dict, SourceMap]:
    """Parse ``path``; a missing file or a syntax error is an :class:`InputError` naming the line."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"file '{path}'", "must exist and be a file", str(path), "check the path")
    text = p.read_text(encoding="utf-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        match = re.search(r"line (\d+)", str(exc))
        where = f"{path}:{match.group(1)}" if match else str(path)
        raise InputError(f"file '{path}'", "must be valid TOML", str(exc), "fix the syntax", where) from None
    return data, SourceMap.from_text(text, str(path))


def check_keys(table: dict, allowed: set, required: set, element: str, source: str) -> None:
    """Unknown keys are typos; missing required keys are named."""
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise InputError(element, f"unknown key(s); allowed are {sorted(allowed)}", unknown,
                         "remove or rename the key", source)
    missing = sorted(required - set(table))
    if missing:
        raise InputError(element, "missing required key(s)", missing, f"add {', '.join(missing)}", source)


def quantity(text, element: str, source: str):
    """A pint quantity from a ``"<number> <unit>"`` string (a bare number is dimensionless)."""
    ureg = registry()
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise InputError(element, "must be a quantity string", text, 'write it as "<number> <unit>"', source)
    if isinstance(text, (int, float)):
        return ureg.Quantity(float(text), "dimensionless")
    try:
        q = ureg.Quantity(text.strip())
    except Exception:
        raise InputError(element, "must be a quantity string", text, 'write it as "<number> <unit>"',
                         source) from None
    if not hasattr(q, "magnitude"):
        q = ureg.Quantity(q)
    return q
