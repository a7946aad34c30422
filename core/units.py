"""Units at the boundary: every number a person edits carries its unit, parsed by pint.

Inside the code everything is SI (m, kg, s, N, rad, Pa). ``to_si("5000 N/mm", "N/m")`` returns
5.0e6; a wrong dimension or a missing unit raises :class:`~core.errors.UnitError` naming the
element.

Quantity strings are data (files people edit, options, studies stored in a shared database), so
they are read by a grammar here and never evaluated: pint's own string parser computes arithmetic
(``"2**2**2 N/mm"`` is 16 N/mm, ``"9**9**9 N/mm"`` never returns). :func:`parse_quantity` accepts

    quantity := number [unit]            number: 5000, -1.5e6, .5, nan, inf (Python's float syntax, no _)
    unit     := term (("*" | "/" | " ") term)*  with an optional leading "1/" ("1/s")
    term     := (name | "(" unit ")") [("^" | "**") exponent]
    exponent := a signed number of at most two digits and three decimals, |exponent| <= 12 ("m^0.5")

and hands only the checked unit text to pint's unit parser (which then meets no number it could
blow up). Every pint entry point of the code base goes through :func:`parse_unit` and
:func:`parse_quantity`.
"""
from __future__ import annotations

import functools
import math
import re

import pint

from core.errors import UnitError

MAX_LENGTH = 200      # characters of a quantity string: a unit nobody writes is longer than this
MAX_EXPONENT = 12.0   # |exponent| of a unit term (m^3, s^-2, m^0.5 are the kinds people write)
MAX_DEPTH = 4         # nested parentheses in a unit
NO_ARITHMETIC = "a number then a unit, e.g. \"5000 N/mm\" (no arithmetic: the number is not evaluated)"

_NUMBER = re.compile(r"\s*([+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|nan|inf(?:inity)?)(?![\w.]))?",
                     re.IGNORECASE)
_NUMBER_GLUED = re.compile(r"\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)(?=[^\W\d])")   # "3s", "5N"
_TOKEN = re.compile(r"\s*(?:(?P<name>[^\W\d]\w*)|(?P<num>\d+(?:\.\d+)?)|(?P<op>\*\*|[*/^()+-])|(?P<bad>\S))")
_EXPONENT = re.compile(r"^\d{1,2}(?:\.\d{1,3})?$")


@functools.cache
def registry() -> pint.UnitRegistry:
    return pint.UnitRegistry(autoconvert_offset_to_baseunit=True)


class _Grammar(Exception):
    """A unit text outside the grammar (the reason in words)."""


def _tokens(text: str) -> list[tuple[str, str]]:
    out, i = [], 0
    while i < len(text):
        m = _TOKEN.match(text, i)
        if m is None:   # only trailing white space is left
            break
        kind = m.lastgroup
        if kind == "bad":
            raise _Grammar(f"character {m.group(kind)!r} is not part of a unit")
        out.append((kind, m.group(kind)))
        i = m.end()
    return out


class _UnitParser:
    """Recursive descent over the tokens of a unit (module docstring); raises :class:`_Grammar`."""

    def __init__(self, tokens):
        self.tokens, self.i, self.depth = tokens, 0, 0

    def peek(self):
        return self.tokens[self.i] if self.i < len(self.tokens) else (None, None)

    def take(self):
        tok = self.peek()
        self.i += 1
        return tok

    def unit(self, top: bool = False) -> None:
        kind, value = self.peek()
        if top and kind == "num" and value == "1":   # "1/s"
            self.take()
            if self.peek() != ("op", "/"):
                raise _Grammar("a number inside a unit")
        else:
            self.term()
        while True:
            kind, value = self.peek()
            if kind == "op" and value in "*/" and value != "**":
                self.take()
                self.term()
            elif kind == "name" or (kind, value) == ("op", "("):
                self.term()          # "N mm": pint's implicit product
            else:
                return

    def term(self) -> None:
        kind, value = self.take()
        if kind == "name":
            pass
        elif (kind, value) == ("op", "("):
            self.depth += 1
            if self.depth > MAX_DEPTH:
                raise _Grammar(f"more than {MAX_DEPTH} nested parentheses")
            self.unit()
            if self.take() != ("op", ")"):
                raise _Grammar("a '(' without its ')'")
            self.depth -= 1
        elif kind == "num":
            raise _Grammar(f"a number ({value}) inside a unit")
        else:
            raise _Grammar(f"{value!r} where a unit name belongs" if value else "a unit name missing at the end")
        if self.peek() in (("op", "^"), ("op", "**")):
            self.take()
            self.exponent()

    def exponent(self) -> None:
        paren = self.peek() == ("op", "(")
        if paren:
            self.take()
        if self.peek() in (("op", "-"), ("op", "+")):
            self.take()
        kind, value = self.take()
        if kind != "num" or not _EXPONENT.match(value) or abs(float(value)) > MAX_EXPONENT:
            raise _Grammar(f"an exponent must be a number of magnitude <= {MAX_EXPONENT:g} (m^3, s^-2, m^0.5), "
                           f"got {value!r}")
        if paren and self.take() != ("op", ")"):
            raise _Grammar("an exponent's '(' without its ')'")
        if self.peek() in (("op", "^"), ("op", "**")):
            raise _Grammar("a power of a power")


def check_unit_text(text: str) -> str:
    """``text`` (stripped) if it is a unit by the grammar of the module docstring; :class:`_Grammar` otherwise."""
    text = text.strip()
    if len(text) > MAX_LENGTH:
        raise _Grammar(f"longer than {MAX_LENGTH} characters")
    if not text:
        return text
    parser = _UnitParser(_tokens(text))
    parser.unit(top=True)
    if parser.i != len(parser.tokens):
        raise _Grammar(f"{parser.peek()[1]!r} is not part of a unit")
    return text


@functools.lru_cache(maxsize=1024)
def _pint_unit(text: str) -> pint.Unit:
    return registry().parse_units(text)


def parse_unit(text, element: str = "unit", source: str | None = None) -> pint.Unit:
    """The pint unit of ``text`` (``"N/mm"``, ``"N*s/m^0.5"``), read by the grammar, never evaluated.

    Raises
    ------
    UnitError
        not a unit by the grammar, or a name pint does not know."""
    if not isinstance(text, str):
        raise UnitError(element, "must be a unit string", text, 'write a unit such as "N/mm"', source)
    try:
        checked = check_unit_text(text)
        unit = _pint_unit(checked) if checked else registry().dimensionless
    except _Grammar as exc:
        raise UnitError(element, f"must be a unit ({exc})", text, 'write a unit such as "N/mm" or "m/s^2"',
                        source) from None
    except Exception:   # pint: an unknown name (UndefinedUnitError), or a name it reads as a number
        raise UnitError(element, "must be a unit pint knows", text, 'write a unit such as "N/mm" or "m/s^2"',
                        source) from None
    return unit


def split_quantity(text: str) -> tuple[int | float, str]:
    """(number, unit text) of a quantity string by the grammar; :class:`_Grammar` if it is not one."""
    if len(text) > MAX_LENGTH:
        raise _Grammar(f"longer than {MAX_LENGTH} characters")
    m = _NUMBER.match(text)
    if m.group(1) is None:
        m = _NUMBER_GLUED.match(text)
        if m is None:
            raise _Grammar("it does not start with a number")
    number = m.group(1)
    value = int(number) if number.lstrip("+-").isdigit() and len(number) < 20 else float(number)
    return value, check_unit_text(text[m.end():])


def parse_quantity(text, element: str = "value", source: str | None = None) -> pint.Quantity:
    """The pint quantity of ``"<number> <unit>"`` (a bare number or ``"<number>"`` is dimensionless).

    Raises
    ------
    UnitError
        ``text`` is not a number followed by a unit the grammar and pint know (module docstring)."""
    ureg = registry()
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise UnitError(element, "must be a quantity string", text, f"write it as {NO_ARITHMETIC}", source)
    if isinstance(text, (int, float)):
        return ureg.Quantity(float(text), "dimensionless")
    try:
        number, unit_text = split_quantity(text)
    except _Grammar as exc:
        raise UnitError(element, f"must be a quantity ({exc})", text, f"write it as {NO_ARITHMETIC}", source) from None
    unit = parse_unit(unit_text, element, source) if unit_text else ureg.dimensionless
    return ureg.Quantity(number, unit)


def conversion_factor(from_unit: str, to_unit: str) -> float:
    """The number that converts a value in ``from_unit`` to ``to_unit`` (``("N/m", "N/mm") -> 0.001``).

    Raises
    ------
    UnitError
        either is not a unit, or they differ in dimension."""
    q = registry().Quantity(1.0, parse_unit(from_unit))
    try:
        return float(q.to(parse_unit(to_unit)).magnitude)
    except pint.DimensionalityError:
        raise UnitError(f"unit '{from_unit}'", f"must convert to '{to_unit}'", from_unit,
                        "pair units of the same dimension") from None


def is_dimensionless(unit: str) -> bool:
    """True for a unit without dimension (``""``, ``"-"``, ``"dimensionless"``, ``"percent"``)."""
    return unit in ("", "-") or parse_unit(unit).dimensionless


def to_si(text: str | float | int, unit: str, element: str = "value", source: str | None = None,
          allow_bare: bool = False, positive: bool = False) -> float:
    """Parse ``text`` (e.g. ``"63.8 N/mm"``) and return its magnitude in the SI ``unit``.

    Parameters
    ----------
    text : quantity string, or a bare number when ``allow_bare`` (dimensionless values)
    unit : SI unit the caller wants, e.g. ``"N/m"``; its dimension is the rule
    element : name of what is parsed, used in error messages
    positive : the value must be > 0 (checked before a missing unit is suggested, so the fix is valid)
    """
    value = _to_si(text, unit, element, source, allow_bare, positive)
    if positive and not value > 0:
        raise UnitError(element, f"must be > 0 {unit}", text, f'give a positive value, e.g. "1 {unit}"', source)
    return value


def _to_si(text, unit, element, source, allow_bare, positive) -> float:
    if isinstance(text, bool):
        raise UnitError(element, f"must be a quantity in {unit}", text, f'write it as "<number> {unit}"', source)
    wanted = parse_unit(unit, "the unit asked for")
    if isinstance(text, (int, float)):
        if not math.isfinite(text):
            raise UnitError(element, "must be a finite number", text, "give a finite value", source)
        if allow_bare or wanted.dimensionless:
            return float(text)
        if positive and not text > 0:
            raise UnitError(element, f"must be > 0 {unit}", text, f'give a positive value, e.g. "1 {unit}"', source)
        raise UnitError(element, f"needs a unit compatible with {unit}", text,
                        f'write it as "{text} {unit}"', source)
    try:
        q = parse_quantity(str(text).strip(), element, source)
    except UnitError:
        raise UnitError(element, f"must be a quantity in {unit}", text,
                        f'write it as "<number> {unit}"', source) from None
    if q.dimensionless and not wanted.dimensionless:
        if positive and not q.magnitude > 0:
            raise UnitError(element, f"must be > 0 {unit}", text, f'give a positive value, e.g. "1 {unit}"', source)
        raise UnitError(element, f"needs a unit compatible with {unit}", text,
                        f'write it as "{q.magnitude} {unit}"', source)
    try:
        value = float(q.to(wanted).magnitude)
    except pint.DimensionalityError:
        raise UnitError(element, f"unit must be compatible with {unit}", text,
                        f"give it in {unit} or an equivalent unit", source) from None
    if not math.isfinite(value):
        raise UnitError(element, "must be a finite quantity (no nan or inf)", text,
                        f'write it as "<number> {unit}" with a finite number', source)
    return value
