"""Reading TOML files people edit, with errors that point to the line.

:mod:`tomllib` gives no line numbers, so :class:`SourceMap` scans the text once for table headers
(``[a.b]``, ``[[a]]`` counted per occurrence) and ``key = value`` lines, and answers
``where("targets", 2, "value") -> "targets/x.toml:31"``. It falls back to the closest enclosing
table or key it found (a key inside an inline table points to the line of that table), then to the
file alone, or to ``file:<unknown_line>`` for a map made with one. This is the one ``file:line``
locator of every file format here (study, target and parameter-set files, rig files, dataset
sidecars).
"""
from __future__ import annotations

import re
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from core.errors import InputError
from core.units import parse_quantity

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r'^\s*("[^"]+"|[A-Za-z0-9_\-]+(?:\s*\.\s*[A-Za-z0-9_\-"]+)*)\s*=')
_INNER_KEY = re.compile(r'("[^"]+"|[A-Za-z0-9_\-]+(?:\s*\.\s*[A-Za-z0-9_\-"]+)*)\s*=')
_STRING = re.compile(r'"(?:[^"\\]|\\.)*"|\'[^\']*\'')
_SCALAR = re.compile(r"[^\s,\]}#]+")
_TRIPLE = ('"""', "'''")


_KEY_PART = re.compile(r'\s*("(?:[^"\\]|\\.)*"|[^.]+)\s*(?:\.|$)')


def _split_key(key: str) -> tuple[str, ...]:
    """``a."b.c".d`` -> ``("a", "b.c", "d")``: a quoted part keeps its dots."""
    return tuple(m.group(1).strip().strip('"') for m in _KEY_PART.finditer(key) if m.group(1).strip())


class _Values:
    """Keys inside values: inline tables (``B3 = { k = ... }``: on the line of the table) and arrays
    of them (``members = [ { from = ... }, ... ]``: item ``i`` is ``("members", i, "from")``), also when
    the array spans lines. The lines of a multi-line string are skipped."""

    def __init__(self, lines: dict):
        self.lines = lines
        self.open: list[list] = []        # [path, items so far - 1 (array) or None (inline table)]
        self.string: str | None = None    # delimiter of an open multi-line string

    @property
    def busy(self) -> bool:
        """True while a value continues on the next line."""
        return bool(self.open) or self.string is not None

    def scan(self, text: str, number: int, path: tuple | None) -> None:
        """Scan ``text``, the rest of line ``number``; ``path`` is the key whose value starts here."""
        i = 0
        if self.string is not None:
            end = text.find(self.string)
            if end < 0:
                return
            i, self.string = end + 3, None
        while i < len(text):
            c = text[i]
            top = self.open[-1] if self.open else None
            if c in " \t,":
                i += 1
                continue
            if c == "#":
                return
            if c in "}]":
                if self.open:
                    self.open.pop()
                i += 1
                continue
            if top is not None and top[1] is None and path is None:   # a key of an inline table
                key = _INNER_KEY.match(text, i)
                if key:
                    path = top[0] + _split_key(key.group(1))
                    self.lines.setdefault(path, number)
                    i = key.end()
                    continue
            if top is not None and top[1] is not None:   # the next item of an array
                top[1] += 1
                path = top[0] + (top[1],)
            if c in "{[":
                self.open.append([path, None if c == "{" else -1])
                path = None
                i += 1
                continue
            path = None
            if text.startswith(_TRIPLE, i):
                end = text.find(text[i:i + 3], i + 3)
                if end < 0:
                    self.string = text[i:i + 3]
                    return
                i = end + 3
                continue
            token = _STRING.match(text, i) or _SCALAR.match(text, i)
            i = token.end() if token else i + 1


@dataclass(frozen=True)
class SourceMap:
    """Line numbers of the keys of one TOML file (1-based)."""

    path: str
    lines: dict
    unknown_line: int | None = None

    @classmethod
    def from_text(cls, text: str, path, unknown_line: int | None = None) -> "SourceMap":
        """Scan ``text`` (the contents of ``path``) once.

        Parameters
        ----------
        text : the TOML text
        path : the file, as it is to appear in messages
        unknown_line : line given for keys of which no prefix is in the file (default: none, the
            file alone)
        """
        lines: dict[tuple, int] = {}
        counters: dict[tuple, int] = {}
        prefix: tuple = ()
        values = _Values(lines)
        for number, line in enumerate(text.splitlines(), start=1):
            if values.busy:
                values.scan(line, number, None)
                continue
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
                keys = prefix + _split_key(key.group(1))
                lines.setdefault(keys, number)
                values.scan(line[key.end():], number, keys)
        return cls(str(path), lines, unknown_line)

    def line(self, *keys) -> int | None:
        """1-based line of the deepest known prefix of ``keys`` (``"bushing", "B3", "k"``), else
        ``unknown_line``."""
        keys = tuple(keys)
        while keys:
            if keys in self.lines:
                return self.lines[keys]
            keys = keys[:-1]
        return self.unknown_line

    def where(self, *keys) -> str:
        """``file:line`` of the deepest known prefix of ``keys`` (the file alone if there is no line)."""
        number = self.line(*keys)
        return self.path if number is None else f"{self.path}:{number}"


def toml_string(text) -> str:
    """``text`` as a TOML basic string (quotes and backslashes escaped), for files this program writes."""
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


BOM = "\ufeff"


def without_bom(text: str) -> str:
    """``text`` without a leading UTF-8 byte-order mark (Windows editors and Excel write one; TOML
    forbids it and would report "Invalid statement" at line 1)."""
    return text[1:] if text.startswith(BOM) else text


def read_text(path) -> str:
    """The text of the file ``path``, which must exist and be UTF-8 (an :class:`InputError` naming the
    first bad byte otherwise); a leading byte-order mark is dropped (:func:`without_bom`)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"file '{path}'", "must exist and be a file", str(path), "check the path")
    data = p.read_bytes()
    try:
        return without_bom(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise InputError(f"file '{path}'", "must be UTF-8 text", f"byte 0x{data[exc.start]:02x} at line {line}",
                         "save the file as UTF-8", f"{path}:{line}") from None


def read_toml(path) -> tuple[dict, SourceMap]:
    """Parse ``path``; a missing file, a file that is not UTF-8 or a syntax error is an
    :class:`InputError` naming the line."""
    return parse_toml(read_text(path), path)


def parse_toml(text: str, path) -> tuple[dict, SourceMap]:
    """Parse ``text`` (the content of the file ``path``, a name for messages: nothing is read); a syntax
    error is an :class:`InputError` naming the line. A leading byte-order mark is dropped (a stored
    study's text is the file's as read, :func:`without_bom`)."""
    text = without_bom(text)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        match = re.search(r"line (\d+)", str(exc))
        where = f"{path}:{match.group(1)}" if match else str(path)
        raise InputError(f"file '{path}'", "must be valid TOML", str(exc), "fix the syntax", where) from None
    return data, SourceMap.from_text(text, str(path))


@contextmanager
def at_source(source: str | None):
    """Point an :class:`InputError` raised inside the block at ``source`` (``file:line``) when it has
    no source of its own; one that already names its source passes unchanged.

    ::

        with at_source(smap.where("optimizer", "settings")):
            check_settings(method, settings, problem)
    """
    try:
        yield
    except InputError as exc:
        if exc.source:
            raise
        raise InputError(exc.element, exc.rule, exc.value, exc.fix, source) from None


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
    """A pint quantity from a ``"<number> <unit>"`` string (a bare number is dimensionless), read by
    the grammar of :mod:`core.units` (never evaluated)."""
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise InputError(element, "must be a quantity string", text, 'write it as "<number> <unit>"', source)
    try:
        return parse_quantity(text.strip() if isinstance(text, str) else text, element, source)
    except InputError:
        raise InputError(element, "must be a quantity string", text, 'write it as "<number> <unit>"',
                         source) from None
