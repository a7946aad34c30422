"""What a rig simulation returns: the solver's raw arrays and the run with its Table 3.1 channels."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core.errors import InputError
from model.rig.sim.reduce import ReducedRig


@dataclass(frozen=True, eq=False)
class RigTrajectory:
    """A simulated rig run, sampled uniformly at ``sample_rate``.

    t : (n,) s; q, qd : (n, m) reduced coordinates and velocities (``ReducedRig.P`` maps them to the
    compiled model's free coordinates, as deviations from the static state);
    channels : names of ``signals`` columns (a1x..a9z, p, F, x as Table 3.1);
    signals : (n, 30) SI (m/s^2, Pa, N, m);
    wire_tension : (n,) N (= channel F); disc_speed, caliper_speed : (n,) rad/s about the axle
    relative to the knuckle hub (Fig. 6.2); caliper_angle : (n,) rad (Fig. 6.4);
    slip_velocity, radial_velocity : (n, n_contacts) m/s, disc relative to pad;
    friction_force : (n, n_contacts) N along the sliding direction, on the disc relative to the pad
    (opposes ``slip_velocity``: negative while the disc slides forward); normal_force (n, n_contacts) N;
    stick : (n, n_contacts) bool (exact for the switch law; ``|u| < stick_tolerance`` otherwise);
    events : [(t s, contact index, "stick"|"slip"|"reversal")] (switch law only);
    work : (n, 3) J or None, integrated power of the wire, friction and damping on the system.
    """
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    channels: tuple[str, ...]
    signals: np.ndarray
    wire_tension: np.ndarray
    disc_speed: np.ndarray
    caliper_speed: np.ndarray
    caliper_angle: np.ndarray
    slip_velocity: np.ndarray
    radial_velocity: np.ndarray
    friction_force: np.ndarray
    normal_force: np.ndarray
    stick: np.ndarray
    contact_names: tuple[str, ...]
    sample_rate: float
    law: str
    solver: str
    wall_time_s: float
    n_rhs: int
    stick_tolerance: float
    pressure: float
    rig: ReducedRig = field(repr=False)
    events: list = field(default_factory=list)
    work: np.ndarray | None = None

    def column(self, name: str) -> np.ndarray:
        if name not in self.channels:
            raise InputError("channel", "must be one of the simulated channels", name, f"choose from {', '.join(self.channels)}")
        return self.signals[:, self.channels.index(name)]


@dataclass(frozen=True, eq=False)
class SolverOutput:
    """What a rig solver returns on the output grid (n,) before channels are formed.

    q, qd, qdd : (n, m) reduced coordinates, velocities, accelerations; friction_force,
    normal_force : (n, n_contacts) N (see :class:`RigTrajectory`); wire_tension : (n,) N;
    stick : (n, n_contacts) bool or None (None: derive it from the slip speed and the stick
    tolerance, smooth laws); events : [(t s, contact index, "stick"|"slip"|"reversal")];
    work : (n, 3) J or None; solver : its name; wall_time_s, n_rhs : its cost."""
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    friction_force: np.ndarray
    normal_force: np.ndarray
    wire_tension: np.ndarray
    solver: str
    wall_time_s: float
    n_rhs: int
    stick: np.ndarray | None = None
    events: list = field(default_factory=list)
    work: np.ndarray | None = None
