"""Static checks on a compiled rig: the wire force at which the pads break away.

The stick model's static configuration gives the pad tangential forces for the preload; the
response is linear in the wire tension (the normal forces stay at the chamber force), so the
break-away tension follows by scaling: *gross* break-away when the total circumferential pad force
reaches sum(mu_s N_i) (the thesis's eq. 4.10 read backwards: T = 2 mu_s N r_e / r_d), *first_pad*
when the more loaded pad alone reaches mu_s N_i (with rigid locks the split between the pads is
set by the structure, see :mod:`model.rig.compile`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import EvaluationFailure


@dataclass(frozen=True)
class Breakaway:
    gross: float        # N, wire tension at which the pads' total friction capacity is used up
    first_pad: float    # N, wire tension at which the more loaded pad reaches mu_s N


def breakaway_wire_force(model, mu_s: float | None = None) -> Breakaway:
    """Break-away wire tension (N) of a compiled rig from its stick statics.

    ``mu_s`` defaults to the static coefficient of the compiled friction law, its peak
    (``model.friction_law.peak()``: the rig file's mu_s for eq. 5.2, with the model's friction
    effects applied)."""
    st = model.static
    if st.wire_tension <= 0:
        raise EvaluationFailure("break-away: the static configuration has no wire preload to scale")
    mu_s = float(model.friction_law.peak()[1]) if mu_s is None else mu_s
    N = np.array([c.normal_force for c in model.contacts])
    per_tension = st.pad_tangential_force / st.wire_tension          # (n_contacts, 2) N per N of wire
    gross = mu_s * N.sum() / per_tension[:, 0].sum()
    first = np.min(mu_s * N / np.linalg.norm(per_tension, axis=1))
    return Breakaway(float(gross), float(first))
