"""Test rigs with one more rigid body, and the continuation of a rig's modes as that body grows.

``with_body`` adds to a spec what a user adds to a copy of the rig file: a ``[rigid.<name>]`` table
and a ``[bushing.<name>]`` to its host (the same records :func:`model.rig.spec.load.load_rig` builds,
through :mod:`model.rig.effects._edit`). The body's own (local) frequency is fixed by construction:
bushing k = m (2 pi f)^2 on x, y, z and k r^2 on rx, ry, rz, inertia m r^2 about every axis, so a
body on a rigid host has all six modes at ``local_hz``.

``continued`` is the reference truth the label tests hold the labels to: the mode that continues the
unmodified rig's A (or B) along a path of one amount (for an added body: its mass, grown from almost
nothing at that fixed local frequency, so its amount and not its tuning changes), followed step by
step by the MAC of the sensor shapes, each step halved until consecutive shapes agree to MAC 0.9. A
path on which that needs a step below 1e-3 in ln(amount) crosses another mode, where "continues" is
not defined: the helper refuses it (an AssertionError), so a test's path must avoid crossings.
"""
from __future__ import annotations

import numpy as np

from model.rig.compile import compile_rig
from model.rig.effects import _edit
from model.rig.modes import mac, modes
from model.rig.spec import types as S

RADIUS = 0.03         # m, the body's radius of gyration (a compact 0.1 m bracket)
STEP_MAC = 0.9        # consecutive shapes of one mode agree at least this well, else the step is halved
MIN_STEP = 1e-3       # in ln(mass): finer than this the continuation gives up (a true crossing)
F_MAX_HZ = 200.0

# issue 22 as a user writes it: a copy of the rig file with a 0.9 kg hose bracket 110 mm behind the caliper
# on a 500 N/mm bushing (its own modes at 112-130 Hz)
ISSUE_BODY = """
[rigid.bracket]
mass = "0.9 kg"
com = "(-276, -25, -24) mm"
inertia = "(460, 460, 460, 0, 0, 0) kg*mm^2"

[bushing.Bbr]
name = "BRACKET_MOUNT"
a = "caliper"
b = "bracket"
at = "(-276, -25, -24) mm"
z_axis = "(0, 0, 1)"
x_axis = "(1, 0, 0)"
k = "(500, 500, 500) N/mm"
kr = "(4067, 4067, 4067) N*mm/deg"
c = "(0, 0, 0) N*s/mm"
cr = "(0, 0, 0) N*mm*s/deg"
"""


def issue_rig_file(folder):
    """Write the issue's rig file (the packaged thesis rig + :data:`ISSUE_BODY`) into ``folder``; its path."""
    from model.rig.spec.load import packaged_rig

    path = folder / "bracket_rig.toml"
    path.write_text(packaged_rig("thesis").read_text() + ISSUE_BODY)
    return path


def with_body(spec, host: str, mass: float, local_hz: float | None, offset=(0.0, 0.0, 0.0), name: str = "bracket",
              damping_ratio: float = 0.0):
    """``spec`` with a rigid body ``name`` of ``mass`` kg on a bushing to ``host`` (a rigid body or
    ``"<flex>.<node>"``) at the host's point + ``offset`` (3,) m, tuned to ``local_hz`` (module
    docstring) and damped at ``damping_ratio`` of the body alone on its bushing; ``local_hz`` None: fixed
    to the host by a fixed joint instead (a stiff body)."""
    at = tuple(np.asarray(_edit.endpoint_point(spec, host), float) + np.asarray(offset, float))
    inertia = tuple((mass * RADIUS ** 2 * np.eye(3)).ravel())
    spec = _edit.with_rigid(spec, S.RigidBody(name, mass, at, inertia, "test"))
    if local_hz is None:
        return _edit.with_joints(spec, add=(S.Joint(f"{name}.fix", "fixed", host, name, at, None, "test"),))
    k = mass * (2 * np.pi * local_hz) ** 2
    c = 2 * damping_ratio * np.sqrt(k * mass)
    return _edit.with_bushing(spec, name, f"mount of {name}", host, name, at, (k,) * 3 + (k * RADIUS ** 2,) * 3,
                              (c,) * 3 + (c * RADIUS ** 2,) * 3, "test")


def _best(result, shape, f_hz):
    """Index of the mode of ``result`` whose shape best matches ``shape``; near ties (0.02) by frequency."""
    macs = np.array([mac(shape, m.shape) for m in result.modes])
    close = np.flatnonzero(macs >= macs.max() - 0.02)
    k = int(min(close, key=lambda i: abs(np.log(result.modes[i].frequency_hz / f_hz))))
    return k, float(macs[k])


def continued(result_at, reference, start: float, end: float) -> dict:
    """{label: (ModalResult at ``end``, index of the mode continuing the label)} for the labels of
    ``reference`` (the unmodified rig's ModalResult), along ``result_at(amount) -> ModalResult`` from
    ``start`` (where the rig is unmodified to MAC 0.99) to ``end`` (both > 0; steps in ln(amount))."""
    lo = result_at(start)
    tracked = {}
    for lab, d in reference.labels.items():
        k, q = _best(lo, reference.modes[d.index].shape, reference.modes[d.index].frequency_hz)
        assert q > 0.99, f"mode {lab} of the unmodified rig not found at the start {start} (MAC {q:.3f})"
        tracked[lab] = k
    here, x, target = lo, np.log(start), np.log(end)
    step = (target - x) / 8
    while abs(target - x) > 1e-12:
        step = max(step, target - x) if step < 0 else min(step, target - x)
        nxt = result_at(end if abs(target - x - step) < 1e-12 else float(np.exp(x + step)))
        moved = {lab: _best(nxt, here.modes[k].shape, here.modes[k].frequency_hz) for lab, k in tracked.items()}
        if min(q for _, q in moved.values()) < STEP_MAC:
            # a step this fine that still changes the shape is a crossing: the continuation is not
            # defined there (the path must be chosen so that it has none)
            assert abs(step) > MIN_STEP, f"the modes {moved} cross another mode near amount {np.exp(x):.4g}"
            step /= 2
            continue
        tracked = {lab: k for lab, (k, _) in moved.items()}
        here, x = nxt, x + step
        step *= 2
    return {lab: (here, k) for lab, k in tracked.items()}


def body_result(base_spec, host, mass, local_hz, offset=(0.0, 0.0, 0.0)):
    """amount -> ModalResult of ``base_spec`` with a body of ``amount`` kg tuned to ``local_hz`` (for
    :func:`continued`: the body grows at a fixed local frequency)."""
    return lambda m: modes(compile_rig(with_body(base_spec, host, m, local_hz, offset)), f_max_hz=F_MAX_HZ)
