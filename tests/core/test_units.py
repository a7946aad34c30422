"""Quantity strings are read by a grammar, never evaluated: pint's own parser computes arithmetic
(``"2**2**2 N/mm"`` is 16 N/mm there, ``"9**9**9 N/mm"`` never returns)."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from core.errors import UnitError
from core.units import conversion_factor, parse_quantity, parse_unit, to_si

ROOT = Path(__file__).resolve().parents[2]

ARITHMETIC = ["2**2**2 N/mm", "5 mm^99", "2*3 N", "1/2 N", "(5) N", "5 N/mm + 3 N/mm", "5 m^0.5^2", "5 (((((m)))))",
              "1e3*1e3 N", "5 N/mm*2", "5 N-m"]
HANGS_PINT = ["9**9**9 N/mm", "9**9**9", "5 mm**9**9**9", "5 m^(9**9)"]   # pint computes these for ever


def refused_in_time(fn, *args, seconds: float = 5.0) -> str:
    """The message of the UnitError ``fn(*args)`` raises, run in a forked child killed after ``seconds``
    (a guard against a hang: Python cannot interrupt one huge integer power, a signal would wait for
    it; not a speed judge, bench/bench_units.py times it)."""
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    here, there = ctx.Pipe(duplex=False)

    def child():
        try:
            fn(*args)
            there.send("accepted")
        except UnitError as exc:
            there.send(f"UnitError: {exc}")
        except BaseException as exc:   # noqa: BLE001 - reported to the parent
            there.send(f"{type(exc).__name__}: {exc}")

    proc = ctx.Process(target=child)
    proc.start()
    proc.join(seconds)
    if proc.is_alive():
        proc.kill()
        proc.join()
        raise AssertionError(f"{fn.__name__}{args} did not return within {seconds} s")
    return here.recv()


@pytest.mark.parametrize("text", ARITHMETIC)
def test_arithmetic_in_a_quantity_is_refused_not_evaluated(text):
    with pytest.raises(UnitError) as info:
        to_si(text, "N/m", element="k")
    assert str(info.value).startswith(f"k: must be a quantity in N/m, got {text!r}")


def test_quantities_that_hang_pint_are_refused():
    for text in HANGS_PINT:
        message = refused_in_time(to_si, text, "N/m", "k")
        assert message.startswith(f"UnitError: k: must be a quantity in N/m, got {text!r}"), message


def test_the_unit_handed_to_pint_never_holds_a_number():
    for text in ("9**9**9", "m**9**9**9", "2 N", "N/mm*2"):
        assert refused_in_time(parse_unit, text).startswith("UnitError: unit: must be a unit ("), text


@pytest.mark.parametrize("text, unit, si", [
    ("5000 N/mm", "N/m", 5e6), ("3s", "s", 3.0), ("1.5e+06 N/m", "N/m", 1.5e6), (".5 mm", "m", 5e-4),
    ("25.08 N*s/m^0.5", "N*s/m^0.5", 25.08), ("50 percent", "dimensionless", 0.5), ("5 1/s", "Hz", 5.0),
    ("5 N/(mm*s)", "N/(m*s)", 5000.0), ("2 kg*mm^2", "kg*m^2", 2e-6), ("3 N mm", "N*m", 3e-3),
    ("7.8e5 Pa", "Pa", 7.8e5), ("10 bar", "Pa", 1e6), ("2 m^(-2)", "1/m^2", 2.0), ("-4 N**1", "N", -4.0),
    ("1 g0", "m/s^2", 9.80665), ("0.25", "dimensionless", 0.25), ("90 deg", "rad", 1.5707963267948966),
])
def test_quantities_people_write_convert_exactly(text, unit, si):
    # closed form: the SI factors of these units (1 bar = 1e5 Pa, g0 = 9.80665 m/s^2 by definition)
    assert to_si(text, unit) == pytest.approx(si, rel=1e-12)


def test_every_quantity_in_the_shipped_files_reads():
    """Each "<number> <unit>" string of the rig, study, target and parameter-set files passes the grammar."""
    number_unit = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\s*[^\W\d]")
    seen = 0

    def strings(value):
        if isinstance(value, str):
            yield value
        elif isinstance(value, dict):
            for v in value.values():
                yield from strings(v)
        elif isinstance(value, list):
            for v in value:
                yield from strings(v)

    for path in [*ROOT.glob("model/rigs/*.toml"), *ROOT.glob("studies/**/*.toml"), *ROOT.glob("targets/*.toml")]:
        for text in strings(tomllib.loads(path.read_text())):
            if number_unit.match(text) and " " in text and len(text) < 40 and not text.startswith("("):
                try:
                    parse_quantity(text)
                except UnitError as exc:
                    if "pint knows" not in str(exc):   # prose such as "2 mm/s run" is not a quantity
                        raise AssertionError(f"{path.name}: {exc}") from None
                seen += 1
    assert seen > 300   # the rig file alone writes ~250 quantities


def test_display_units_go_through_the_grammar():
    assert conversion_factor("N/m", "N/mm") == pytest.approx(1e-3, rel=1e-15)
    assert "must convert to" in refused_in_time(_display_error, "N/m=9**9**9 N/mm")


def _display_error(spec):
    from calib.present.display import display_units
    from core.errors import InputError

    try:
        display_units(spec)
    except InputError as exc:
        raise UnitError(exc.element, exc.rule, exc.value, exc.fix) from None
