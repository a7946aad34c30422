"""The one place a rig's pad friction law is built: from the rig file's ``[friction]`` and the effects.

``rig_friction_law(spec, kind, effects)``:

- ``"adams"``: eq. (5.2) :class:`~model.friction.AdamsStepLaw` (mu_s, mu_d, v_s, v_d), the law of the
  compiled model (slip-state linearisation) and the default of the driven run;
- ``"regularized"``: Appendix B's :class:`~model.friction.ExponentialLaw` with mag = mu_d,
  fr = mu_s/mu_d, beta = 5/v_s (the rise is complete by v_s), alfa = 3/v_d (decayed to mu_d by ~v_d),
  epsi = 1;
- ``"switch"``: Coulomb :class:`~model.friction.SwitchLaw` mu_s / mu_d (event-driven; the pads stick
  exactly or on their stick springs, ``contact_law.tangential_stiffness``).

Each effect's :meth:`~model.rig.effects.Effect.friction_law` hook then acts on the law, in order, so a
friction effect reaches modes, statics, both time-simulation paths and the static-friction feature.
"""
from __future__ import annotations

from core.errors import InputError
from model.friction import AdamsStepLaw, ExponentialLaw, SwitchLaw

FRICTION_KINDS = ("adams", "regularized", "switch")


def rig_friction_law(spec, kind: str = "adams", effects=()):
    """The pad friction law of ``kind`` for ``spec`` (see the module docstring) with ``effects`` applied."""
    f = spec.friction
    if kind == "adams":
        law = AdamsStepLaw(mu_s=f.mu_s, mu_d=f.mu_d, v_s=f.v_s, v_d=f.v_d)
    elif kind == "regularized":
        law = ExponentialLaw(mag=f.mu_d, fr=f.mu_s / f.mu_d, alfa=3.0 / f.v_d, beta=5.0 / f.v_s, epsi=1.0)
    elif kind == "switch":
        law = SwitchLaw(mu_s=f.mu_s, mu_k=f.mu_d)
    else:
        raise InputError("friction law", f"must be one of {FRICTION_KINDS}", kind, 'use "adams"')
    for e in effects:
        law = e.friction_law(law, kind, spec)
    return law
