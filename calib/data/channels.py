"""The 30 measurement channels of the creep-groan rig (thesis Table 3.1).

Signals 1-27 are nine AC-coupled triaxial accelerometers a1..a9 (x, y, z each), 28 the brake
pipe pressure load cell ``p``, 29 the hydraulic cylinder rod force ``F`` and 30 the rod position
``x`` (DC coupled). Appendix C's ODS uses the first 24 columns (a1..a8); a9 sits on the rotating
disc edge and is left out of the shapes.

The sensor positions of the rig are in the thesis's spreadsheet ``Coordinates for ODS.xls``,
which the thesis does not print. :data:`ILLUSTRATIVE_POSITIONS_M` is therefore NOT measured: it
places the sensors inside the plot box of Appendix C (``axis([1.3 1.8 0.4 1 0.2 1])`` m), pairwise
as Table 3.1 describes, so that synthetic datasets and the ODS plots have a plausible geometry.
A real measurement brings its own coordinates (see :mod:`calib.data.importers`).
"""
from __future__ import annotations

import numpy as np

ACCELEROMETERS: tuple[tuple[str, str], ...] = (
    ("a1", "caliper top"), ("a2", "caliper bottom"), ("a3", "carrier top"),
    ("a4", "carrier bottom"), ("a5", "knuckle top"), ("a6", "knuckle bottom"),
    ("a7", "UCA ball joint"), ("a8", "UCA arm"), ("a9", "disc edge"),
)
AXES = ("x", "y", "z")
ACCELERATION_CHANNELS: tuple[str, ...] = tuple(f"{s}{a}" for s, _ in ACCELEROMETERS for a in AXES)
ODS_SENSORS: tuple[str, ...] = tuple(s for s, _ in ACCELEROMETERS[:8])

# name -> (quantity, coupling, placement) for the DC channels 28-30
DC_CHANNELS: dict[str, tuple[str, str]] = {
    "p": ("pressure", "brake pipe / cylinder"),
    "F": ("force", "hydraulic cylinder rod"),
    "x": ("position", "hydraulic cylinder rod"),
}
CHANNEL_NAMES: tuple[str, ...] = ACCELERATION_CHANNELS + tuple(DC_CHANNELS)

SI_UNITS: dict[str, str] = {"acceleration": "m/s^2", "pressure": "Pa", "force": "N", "position": "m"}

# Illustrative (not measured) positions in the rig frame, m; see the module docstring.
ILLUSTRATIVE_POSITIONS_M: dict[str, tuple[float, float, float]] = {
    "a1": (1.50, 0.70, 0.66), "a2": (1.50, 0.70, 0.50),   # caliper top / bottom
    "a3": (1.56, 0.68, 0.68), "a4": (1.56, 0.68, 0.46),   # carrier top / bottom
    "a5": (1.62, 0.62, 0.80), "a6": (1.62, 0.62, 0.36),   # knuckle top / bottom
    "a7": (1.58, 0.55, 0.88), "a8": (1.45, 0.50, 0.90),   # UCA ball joint / arm
    "a9": (1.40, 0.72, 0.58),                               # disc edge
}
# DC sensors: where the rod meets the wire (illustrative as well)
ILLUSTRATIVE_DC_POSITION_M = (1.30, 0.72, 0.58)
ROD_DIRECTION = (1.0, 0.0, 0.0)


def sensor_of(channel: str) -> str:
    """``"a3y" -> "a3"``; DC channels are their own sensor."""
    return channel[:-1] if channel in ACCELERATION_CHANNELS else channel


def axis_vector(channel: str) -> np.ndarray:
    """Unit vector of an accelerometer channel along its rig axis (x, y, z)."""
    v = np.zeros(3)
    v[AXES.index(channel[-1])] = 1.0
    return v
