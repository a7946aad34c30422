"""A named, bounded parameter vector: the one place that flattens and unflattens calibration parameters.

A parameter is addressed by a readable path into the model description (``k1``, ``friction.mag``,
later ``bushing.B3.k.z``), has an SI unit, a nominal value, bounds and a scale. On a ``log`` scale the
optimizer sees ``ln(value)``; on ``lin`` it sees the value. A *tie* makes one path follow another
(``Bushing_2 = Bushing_1``): tied paths are not free, they take the value of their leader.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from core.errors import InputError

SCALES = ("lin", "log")


@dataclass(frozen=True)
class Physical:
    """The values a parameter can physically take (SI): ``low`` .. ``high``, ``low`` itself excluded
    when ``low_open``; ``rule`` says it in words ("> 0", "a friction coefficient in [0, 2]", ...)."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    rule: str = "finite"

    def allows(self, value: float) -> bool:
        return (value > self.low if self.low_open else value >= self.low) and value <= self.high


@dataclass(frozen=True)
class Parameter:
    """One calibration parameter.

    path : address in the model description; unit : SI unit of ``nominal``/``lower``/``upper``;
    scale : "lin" or "log" (log needs ``lower > 0``); physical : the values it can physically take
    (a study's bounds must lie within them).
    """

    path: str
    unit: str
    nominal: float
    lower: float
    upper: float
    scale: str = "lin"
    physical: Physical = field(default_factory=Physical)

    def __post_init__(self):
        if self.scale not in SCALES:
            raise InputError(f"parameter '{self.path}'", f"scale must be one of {SCALES}", self.scale,
                             'write scale = "lin" or "log"')
        if not (math.isfinite(self.lower) and math.isfinite(self.upper) and self.lower < self.upper):
            raise InputError(f"parameter '{self.path}'", "bounds must be finite with lower < upper",
                             (self.lower, self.upper), "give bounds = [low, high] with low < high")
        if self.scale == "log" and self.lower <= 0:
            raise InputError(f"parameter '{self.path}'", "a log-scale parameter needs lower > 0",
                             self.lower, 'use a positive lower bound or scale = "lin"')

    def to_internal(self, value: float) -> float:
        return math.log(value) if self.scale == "log" else float(value)

    def to_value(self, internal: float) -> float:
        return math.exp(internal) if self.scale == "log" else float(internal)


@dataclass(frozen=True)
class ParameterSpace:
    """Free parameters (in order) and ties ``follower path -> leader path``.

    Every value dictionary this class produces maps *every* path (free and tied) to its SI value.
    """

    parameters: tuple[Parameter, ...]
    ties: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        paths = [p.path for p in self.parameters]
        dup = sorted({p for p in paths if paths.count(p) > 1})
        if dup:
            raise InputError("parameters", "each path may appear once", dup, "remove the duplicate entries")
        for follower, leader in self.ties.items():
            if leader not in paths:
                raise InputError(f"tie '{follower} = {leader}'", "the leader must be a free parameter", leader,
                                 "tie to a path listed under [[parameters]]")
            if follower in paths:
                raise InputError(f"tie '{follower} = {leader}'", "a tied path cannot also be free", follower,
                                 "remove it from [[parameters]] or from [ties]")

    # -- names -----------------------------------------------------------------------------------
    @property
    def paths(self) -> tuple[str, ...]:
        """Free parameter paths, in vector order."""
        return tuple(p.path for p in self.parameters)

    @property
    def all_paths(self) -> tuple[str, ...]:
        return self.paths + tuple(self.ties)

    def __len__(self) -> int:
        return len(self.parameters)

    def __getitem__(self, path: str) -> Parameter:
        for p in self.parameters:
            if p.path == path:
                return p
        raise KeyError(path)

    # -- vectors ---------------------------------------------------------------------------------
    def nominal(self) -> dict[str, float]:
        return self.expand({p.path: p.nominal for p in self.parameters})

    def expand(self, free: dict[str, float]) -> dict[str, float]:
        """Add the tied paths to a dict of free values."""
        out = {p.path: (float(free[p.path]) if isinstance(free[p.path], (int, float, np.floating)) else free[p.path])
               for p in self.parameters}
        out.update({follower: out[leader] for follower, leader in self.ties.items()})
        return out

    def as_vector(self, values: dict[str, float], internal: bool = True) -> np.ndarray:
        """(n_free,) vector of ``values`` (internal coordinates: ln for log parameters)."""
        return np.array([p.to_internal(values[p.path]) if internal else float(values[p.path])
                         for p in self.parameters])

    def with_values(self, x, internal: bool = True) -> dict[str, float]:
        """Values of every path from a (n_free,) vector (internal coordinates by default)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (len(self.parameters),):
            raise InputError("parameter vector", f"must have shape ({len(self.parameters)},)", x.shape,
                             "pass one entry per free parameter")
        free = {p.path: (p.to_value(xi) if internal else float(xi)) for p, xi in zip(self.parameters, x)}
        return self.expand(free)

    def bounds(self, internal: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each (n_free,), in internal coordinates by default."""
        lo = np.array([p.to_internal(p.lower) if internal else p.lower for p in self.parameters])
        hi = np.array([p.to_internal(p.upper) if internal else p.upper for p in self.parameters])
        return lo, hi

    def units(self) -> dict[str, str]:
        return {p.path: p.unit for p in self.parameters}

    def subset(self, paths) -> "ParameterSpace":
        keep = [self[p] for p in paths]
        ties = {f: l for f, l in self.ties.items() if l in paths}
        return ParameterSpace(tuple(keep), ties)

    def with_nominal(self, values: dict[str, float]) -> "ParameterSpace":
        return ParameterSpace(tuple(replace(p, nominal=values.get(p.path, p.nominal)) for p in self.parameters),
                              dict(self.ties))
