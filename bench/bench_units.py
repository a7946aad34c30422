"""Benchmark: refusing a quantity that pint would evaluate for ever against parsing a plain one.

``python bench/bench_units.py [--repeat 2000]``. Times :func:`core.units.to_si` on ``"5000 N/mm"``
(the baseline, measured in the same run), on ``"9**9**9 N/mm"`` (pint's own parser computes 9^387420489
and does not return) and on a 200-character unit, and prints each per call and as a ratio to the
baseline. The issue's bound: the refusal well under 0.1 s.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.errors import UnitError  # noqa: E402
from core.units import to_si  # noqa: E402


def per_call(text: str, repeat: int) -> float:
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(repeat):
            try:
                to_si(text, "N/m")
            except UnitError:
                pass
        best = min(best, (time.perf_counter() - t) / repeat)
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2000)
    args = ap.parse_args()
    to_si("1 N/m", "N/m")   # the registry is built once (~0.5 s) before timing
    base = per_call("5000 N/mm", args.repeat)
    print(f"baseline '5000 N/mm' parsed: {base * 1e6:.1f} us per call")
    for text in ("9**9**9 N/mm", "5 mm**9**9**9", "5 " + "*".join(["N"] * 99) + "/mm"):
        t = per_call(text, args.repeat)
        shown = text if len(text) < 30 else text[:27] + "..."
        print(f"'{shown}': {t * 1e6:.1f} us per call, {t / base:.2f}x the baseline ({t / 0.1:.1e} of the 0.1 s bound)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
