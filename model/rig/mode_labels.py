"""Which stick mode is mode A and which mode B: labels by shape against a reference, never by a body's
local resonance (issue 22).

A label names a mode of *the rig*: the thesis's ODS mode A ("translational") and mode B ("rotational,
with a pivot"), Table 4.1. Two things decide it, in this order:

1. **Whose mode it is.** A mode whose kinetic energy sits mostly (more than
   :data:`LOCAL_ENERGY_LIMIT`) in bodies the reference does not know never takes a label: it is a
   local resonance of those bodies (a bracket on a soft bushing, a frame under the consoles), however
   much it moves the sensors. The bodies the reference knows are the reference rig's bodies; without
   a reference rig (a rig file on its own, or ODS shapes measured at the sensors) they are the rig's
   bodies less its :func:`appendages`, the bodies that hang on one other body and carry no sensor,
   contact or load (a bracket added to a copy of the rig file is one; the thesis rig has none).
2. **Which shape it has.** With a reference (:class:`ModeReference`: the labelled modes of the
   unmodified rig, or measured ODS shapes), each label goes to the eligible mode whose sensor shape
   has the largest MAC with the reference's shape, at least ``min_mac`` (default
   :data:`LABEL_MAC_MIN`). Without one, mode A is the eligible mode with the largest translation share
   at the corner sensors and mode B the one with the largest rotation share (each at least 0.5), the
   thesis's description of the ODS.

**Ambiguity.** Two candidates within :data:`AMBIGUITY_MARGIN` of each other (MAC or share) make the
label ambiguous. With a reference the one nearer the reference's frequency (in |ln f / f_ref|) takes
it; without one the larger share does; either way the decision says so (:attr:`LabelDecision.note`)
and callers that fit the label's frequency refuse it (:meth:`model.rig.modes.ModalResult.unambiguous`).
A label whose best match is the other label's mode is ambiguous too (the two reference shapes merged);
candidates within the margin of being local count as rivals, and a label whose mode is itself within
the margin of the energy limit is ambiguous. Frequency only breaks ties: a large change legitimately
moves a mode far (a disc twice as heavy takes B from 48.9 to 43.4 Hz, MAC 0.74, while a 50.4 Hz mode
holds 0.45 of its shape).

Why these numbers: if a reference mode mixes with one neighbour by an angle theta, the two
continuations have MAC cos^2 theta and sin^2 theta with it; MAC 0.5 is the half-way point, above which
at most one of them holds the majority of the reference shape, and a MAC gap below 0.1 (cos 2 theta <
0.1) means the shape is split within 55:45, where which mode "continues" the reference is decided by
less than a tenth of it. The shares are fractions of the same kind (of the corner motion explained),
so the same margin applies. "Mostly" in the energy rule is the same majority.
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from core.errors import InputError

LABELS = ("A", "B")
LOCAL_ENERGY_LIMIT = 0.5   # a mode with more of its kinetic energy in unknown bodies is theirs, not the rig's
LABEL_MAC_MIN = 0.5        # a continuation holds the majority of the reference shape
SHARE_MIN = 0.5            # without a reference: A translates, B rotates, by more than half of the corner motion
AMBIGUITY_MARGIN = 0.1     # two candidates closer than this (MAC or share) split the reference 55:45 or closer


@dataclass(frozen=True, eq=False)
class ModeReference:
    """What labels are given against.

    shapes : {label: (n_channels,) complex} sensor shapes of the reference modes (one per label it has);
    frequencies_hz : {label: Hz} their frequencies (the tie-breaker); channels : the sensor channels of
    the shapes (``"a1.x"``, ...); bodies : the reference rig's body names (rigid and flexible), or None
    when the reference is not a rig (measured ODS shapes): then the rig's bodies less its appendages;
    source : what the reference is, for tables and messages.
    """

    shapes: Mapping[str, np.ndarray]
    frequencies_hz: Mapping[str, float]
    channels: tuple[str, ...]
    bodies: frozenset | None
    source: str

    def __post_init__(self):
        for label, shape in self.shapes.items():
            if label not in LABELS:
                raise InputError("mode reference", f"labels must be among {LABELS}", label, "use A or B")
            if len(shape) != len(self.channels):
                raise InputError(f"mode reference shape {label}", f"must have {len(self.channels)} channels",
                                 len(shape), "give one entry per channel")
            if label not in self.frequencies_hz:
                raise InputError(f"mode reference {label}", "needs a frequency", None, "give frequencies_hz[label]")


@dataclass(frozen=True)
class LabelDecision:
    """How one label was given.

    index : the labelled mode's position in :attr:`model.rig.modes.ModalResult.modes` (None: no mode
    takes the label); score : its MAC with the reference shape (criterion ``"mac"``) or its share
    (``"share"``); rival, rival_score : the runner-up (None, nan if none); ambiguous : a rival within
    :data:`AMBIGUITY_MARGIN`, or another cause of the module docstring's "Ambiguity"; note : why it
    is ambiguous or why no mode takes the label, "" when the label is clear.
    """

    label: str
    index: int | None
    criterion: str
    score: float = float("nan")
    rival: int | None = None
    rival_score: float = float("nan")
    ambiguous: bool = False
    note: str = ""

    def to_dict(self, modes) -> dict:
        """JSON-ready, SI (``mode`` and ``rival_mode`` are mode numbers, 1-based as in the table; None
        where there is none)."""
        number = lambda i: None if i is None else modes[i].number  # noqa: E731
        hz = lambda i: None if i is None else modes[i].frequency_hz  # noqa: E731
        nan = lambda x: None if x != x else x  # noqa: E731
        return {"label": self.label, "mode": number(self.index), "frequency_hz": hz(self.index),
                "criterion": self.criterion, "score": nan(self.score), "rival_mode": number(self.rival),
                "rival_frequency_hz": hz(self.rival), "rival_score": nan(self.rival_score),
                "ambiguous": self.ambiguous, "note": self.note}


def reference_from(result, model, source: str | None = None) -> ModeReference:
    """The labelled modes of ``result`` (a :class:`~model.rig.modes.ModalResult` of ``model``) as a
    reference: their shapes and frequencies, the bodies of ``model``'s spec (with its effects applied)."""
    found = {lab: result.modes[d.index] for lab, d in result.labels.items() if d.index is not None}
    spec = model.spec
    return ModeReference(MappingProxyType({k: m.shape for k, m in found.items()}),
                         MappingProxyType({k: m.frequency_hz for k, m in found.items()}), tuple(result.channels),
                         frozenset(spec.rigid) | frozenset(spec.flex),
                         source or f"rig '{spec.name}' ({spec.bushing_set} bushings, {result.state} state)")


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2) of two complex shapes."""
    return float(abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))


def appendages(spec) -> frozenset:
    """The bodies of ``spec`` that hang on the rig rather than belong to it: a body connected to exactly
    one other body (or to ground alone), by any number of joints, bushings or springs, that carries no
    sensor, pad contact, wire, chamber or drive, removed again and again (a bracket on the caliper, a
    bracket on that bracket). The thesis rig has none."""
    body = lambda endpoint: endpoint.partition(".")[0]  # noqa: E731
    links = [(j.a, j.b) for j in spec.joints.values()] + [(b.a, b.b) for b in spec.bushings.values()]
    links += [(s.a, s.b) for s in spec.springs.values()]
    links = [(body(a), body(b)) for a, b in links if body(a) != body(b)]
    anchored = {body(s.body) for s in spec.sensors.values()} | {body(c.pad) for c in spec.contacts.values()}
    anchored |= {body(c.disc) for c in spec.contacts.values()} | {body(e) for e in (
        spec.wire.a, spec.wire.b, spec.chamber.a, spec.chamber.b)}
    drive = spec.joints[spec.drive.joint]
    anchored |= {body(drive.a), body(drive.b)}
    remaining = set(spec.rigid) | set(spec.flex)
    pruned: set = set()
    while True:
        leaves = [n for n in remaining - anchored
                  if len({b if a == n else a for a, b in links if n in (a, b)} - pruned) <= 1]
        if not leaves:
            return frozenset(pruned)
        pruned |= set(leaves)
        remaining -= set(leaves)


def known_bodies(model, reference: ModeReference | None) -> frozenset:
    """The coordinate bodies of ``model`` (rigid groups, flexible bodies: the prefixes of
    ``model.full_names``) that the reference knows: those with a member among ``reference.bodies``, or,
    without a reference rig, among the rig's bodies less its :func:`appendages`."""
    if reference is not None and reference.bodies is not None:
        members = reference.bodies
    else:
        members = (frozenset(model.spec.rigid) | frozenset(model.spec.flex)) - appendages(model.spec)
    groups = {g: set(m) for g, m in model.rigid_groups.items()}
    known = {g for g, m in groups.items() if m & members}
    return frozenset(known | (set(model.spec.flex) & members))


def _describe(modes, k, score, what) -> str:
    m = modes[k]
    return f"mode {m.number} ({m.frequency_hz:.2f} Hz, {what} {score:.2f})"


def _foreign(mode, known) -> str:
    """Where a mode's unknown-body energy sits: "0.55 of its kinetic energy in bodies the reference does
    not have ('bracket' 0.55)" (the largest such body)."""
    body, share = max(((b, e) for b, e in mode.kinetic_energy.items() if b not in known), key=lambda kv: kv[1],
                      default=("none", 0.0))
    return (f"{mode.foreign_energy:.2f} of its kinetic energy in bodies the reference does not have "
            f"('{body}' {share:.2f})")


@dataclass(frozen=True)
class _Criterion:
    """One label's criterion: score(k) of mode k, its name, the minimum, the reference frequency (None: no
    tie-break by frequency)."""
    label: str
    kind: str
    what: str
    score: object
    minimum: float
    f_ref: float | None


def label_modes(modes, band, reference: ModeReference | None, known: frozenset, min_mac: float = LABEL_MAC_MIN,
                margin: float = AMBIGUITY_MARGIN) -> dict[str, LabelDecision]:
    """Decide labels A and B for ``modes`` (:class:`~model.rig.modes.Mode` s with ``shape``, shares,
    ``kinetic_energy`` and ``foreign_energy`` set), candidates the indices ``band``, ``known`` the bodies
    the reference knows (:func:`known_bodies`; ``foreign_energy`` is the energy outside them) (module
    docstring).

    Returns {label: LabelDecision} for every label (with a reference: the labels it has), A first.
    """
    if reference is None:
        criteria = [_Criterion("A", "share", "translation share", lambda k: modes[k].translation_score, SHARE_MIN, None),
                    _Criterion("B", "share", "rotation share", lambda k: modes[k].rotation_score, SHARE_MIN, None)]
    else:
        table = {lab: {k: mac(shape, modes[k].shape) for k in band} for lab, shape in reference.shapes.items()}
        criteria = [_Criterion(lab, "mac", "MAC", table[lab].__getitem__, min_mac, reference.frequencies_hz[lab])
                    for lab in LABELS if lab in table]
        # the label with the clearer match chooses first (A and B cannot share a mode)
        eligible = [k for k in band if modes[k].foreign_energy <= LOCAL_ENERGY_LIMIT]
        criteria.sort(key=lambda c: -max((c.score(k) for k in eligible), default=0.0))
    out, taken = {}, {}
    for c in criteria:
        out[c.label] = _decide(modes, band, c, taken, margin, known,
                                "" if reference is None else reference.source)
        if out[c.label].index is not None:
            taken[out[c.label].index] = c.label
    return {lab: out[lab] for lab in LABELS if lab in out}


def _decide(modes, band, c: _Criterion, taken: dict, margin: float, known, source: str) -> LabelDecision:
    """One label: the best eligible mode by ``c``, ambiguous when a rival is within ``margin`` on the
    score while within ``margin`` of being eligible, or when the chosen mode is itself within ``margin``
    of the energy limit."""
    eligible = [k for k in band if modes[k].foreign_energy <= LOCAL_ENERGY_LIMIT]
    near = [k for k in band if modes[k].foreign_energy <= LOCAL_ENERGY_LIMIT + margin]
    free = sorted((k for k in eligible if k not in taken), key=lambda k: -c.score(k))
    if not free or c.score(free[0]) < c.minimum:
        shown = f"the best, {_describe(modes, free[0], c.score(free[0]), c.what)}, is" if free else "no eligible mode is"
        against = f" (reference: {source}, {c.label} at {c.f_ref:.2f} Hz)" if c.f_ref is not None else ""
        note = f"{shown} below the threshold {c.minimum:g}{against}"
        left = [k for k in band if k not in eligible and (not free or c.score(k) > c.score(free[0]))]
        if left:
            k = max(left, key=c.score)
            note += f"; {_describe(modes, k, c.score(k), c.what)} is left out: it has {_foreign(modes[k], known)}"
        return LabelDecision(c.label, None, c.kind, note=note)
    top = c.score(free[0])
    close = [k for k in free if c.score(k) >= top - margin]
    chosen = free[0] if c.f_ref is None else min(
        (k for k in close if c.score(k) >= c.minimum), key=lambda k: abs(np.log(modes[k].frequency_hz / c.f_ref)))
    notes = []
    if len(close) > 1:
        pair = " and ".join(_describe(modes, k, c.score(k), c.what) for k in close[:2])
        passing = [k for k in close if c.score(k) >= c.minimum]
        rule = ("with no reference shape to compare, the larger share is taken" if c.f_ref is None else
                f"the one nearer the reference's {c.f_ref:.2f} Hz is taken" if len(passing) > 1 else
                f"the larger is taken, the other being below the threshold {c.minimum:g}")
        notes.append(f"{pair} are within the margin {margin:g}; {rule}")
    rivals = [k for k in near if k not in eligible and k not in taken and c.score(k) >= c.score(chosen) - margin]
    for k in rivals[:1]:
        notes.append(f"{_describe(modes, k, c.score(k), c.what)} holds mode {c.label}'s shape as well but has "
                     f"{_foreign(modes[k], known)}, within {margin:g} of the limit {LOCAL_ENERGY_LIMIT:g}")
    if modes[chosen].foreign_energy > LOCAL_ENERGY_LIMIT - margin:
        notes.append(f"the mode taken has {_foreign(modes[chosen], known)}, within {margin:g} of the limit "
                     f"{LOCAL_ENERGY_LIMIT:g}")
    merged = [k for k in taken if k in band and c.score(k) > c.score(chosen)]
    if c.f_ref is not None and merged and max(c.score(k) for k in merged) >= c.minimum:
        k = max(merged, key=c.score)
        notes.append(f"its best match, {_describe(modes, k, c.score(k), c.what)}, is mode {taken[k]}'s: the "
                     f"reference shapes of {taken[k]} and {c.label} merged")
    others = [k for k in free if k != chosen] + rivals
    rival = max(others, key=c.score) if others else None
    return LabelDecision(c.label, chosen, c.kind, c.score(chosen), rival,
                         c.score(rival) if rival is not None else float("nan"), bool(notes), "; ".join(notes))


__all__ = ["AMBIGUITY_MARGIN", "LABELS", "LABEL_MAC_MIN", "LOCAL_ENERGY_LIMIT", "LabelDecision", "ModeReference",
           "SHARE_MIN", "appendages", "known_bodies", "label_modes", "mac", "reference_from"]
