"""The rig description as frozen, validated data (the "spec"; SI units, global frame).

A :class:`RigSpec` is produced by :func:`model.rig.spec.load.load_rig` from a TOML file and never
mutated; parameter overrides (:mod:`model.rig.spec.params`) return a new spec. Vectors are tuples of
floats (m, or dimensionless for directions); ``source`` is ``"file:line"`` for error messages.

Endpoints of connections are strings: ``"ground"``, the name of a rigid body, or
``"<flex>.<node>"`` (a node of a flexible body's beam model).
"""
from __future__ import annotations

import math

from dataclasses import dataclass, field

Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]

JOINT_TYPES = ("fixed", "spherical", "revolute", "cylindrical", "translational")
SECTION_KINDS = {"round": ("d",), "tube": ("d", "t"), "rect": ("b", "h"), "box": ("b", "h", "t")}
BUSHING_AXES = ("x", "y", "z", "rx", "ry", "rz")

# keys the rig file may use, per table kind ("" = top level); anything else is an error
FILE_KEYS = {
    "": {"rig", "material", "rigid", "flex", "joint", "bushing", "bushing_set", "spring", "wire", "chamber", "drive",
         "contact", "contact_law", "friction", "sensor"},
    "rig": {"name", "source"},
    "material": {"E", "nu", "density"},
    "rigid": {"mass", "com", "inertia", "effective_inertia"},
    "flex": {"material", "mass", "modes", "stiffness_damping", "stiffness_scale", "nodes", "members"},
    "member": {"from", "to", "section", "d", "t", "b", "h", "up", "elements"},
    "joint": {"type", "a", "b", "at", "axis"},
    "bushing": {"name", "a", "b", "at", "z_axis", "x_axis", "k", "kr", "c", "cr"},
    "bushing_set": {"k", "kr", "c", "cr"},
    "spring": {"a", "b", "a_at", "b_at", "k", "c"},
    "wire": {"name", "a", "a_at", "b", "length", "stiffness_coefficient", "damping_coefficient", "preload"},
    "chamber": {"name", "a", "b", "direction", "force", "pressure", "piston_radius"},
    "drive": {"joint", "speed"},
    "contact": {"name", "pad", "disc", "at", "normal"},
    "contact_law": {"k", "exponent", "c_max", "penetration_depth", "tangential_stiffness", "tangential_damping"},
    "friction": {"law", "mu_s", "mu_d", "v_s", "v_d", "slip_speed"},
    "sensor": {"placement", "signals", "body", "at", "axes"},
}


@dataclass(frozen=True)
class Material:
    name: str
    E: float          # Pa
    nu: float         # -
    density: float    # kg/m^3
    source: str = ""


@dataclass(frozen=True)
class RigidBody:
    """Rigid lumped mass: ``mass`` kg, ``com`` m, ``inertia`` (3x3 as 9-tuple, row major) kg*m^2 about com.

    ``effective_inertia``: the file declares the inertia an effective (lumped) quantity, e.g. a spin
    inertia that carries rotating inertia the model does not represent elsewhere; such a tensor need
    not satisfy the triangle inequality of a real body's principal moments (it must stay positive
    definite)."""
    name: str
    mass: float
    com: Vec3
    inertia: tuple[float, ...]
    source: str = ""
    effective_inertia: bool = False


@dataclass(frozen=True)
class Member:
    """A straight beam between two nodes, meshed with ``elements`` 3D Euler-Bernoulli elements;
    ``stiffness_scale`` (-) multiplies its element stiffness (not its mass): a member group softer or
    stiffer than beam theory of its section (the ``member_stiffness`` effect; 1 in rig files)."""
    a: str
    b: str
    section: str
    dims: tuple[tuple[str, float], ...]   # (("d", 0.016),) in m
    elements: int
    up: Vec3 | None = None
    stiffness_scale: float = 1.0


@dataclass(frozen=True)
class FlexBody:
    """Flexible body: beam model + Craig-Bampton settings.

    ``mass`` (kg) is the part mass the beam model is scaled to; ``modes`` the number of retained
    fixed-interface modes; ``stiffness_damping`` beta (s) in C = beta*K; ``stiffness_scale`` (-)
    multiplies the beam model's stiffness: the estimated effective stiffness of the beam-frame
    idealisation of a cast or forged part (1 = beam theory of the given sections).
    """
    name: str
    material: str
    mass: float
    modes: int
    stiffness_damping: float
    nodes: tuple[tuple[str, Vec3], ...]
    members: tuple[Member, ...]
    source: str = ""
    stiffness_scale: float = 1.0

    def node(self, name: str) -> Vec3:
        return dict(self.nodes)[name]


@dataclass(frozen=True)
class Joint:
    name: str
    type: str
    a: str
    b: str
    at: Vec3
    axis: Vec3 | None
    source: str = ""


@dataclass(frozen=True)
class BushingValues:
    """Diagonal stiffness (N/m x3, N*m/rad x3) and damping (N*s/m x3, N*m*s/rad x3) in the bushing frame."""
    k: Vec6
    c: Vec6
    source: str = ""


@dataclass(frozen=True)
class Bushing:
    """Bushing geometry; its values come from the selected bushing set. ``frame`` columns = local x, y, z."""
    name: str
    label: str
    a: str
    b: str
    at: Vec3
    frame: tuple[float, ...]   # 3x3 row major, columns are the local axes in global coordinates
    source: str = ""


@dataclass(frozen=True)
class Spring:
    """Point-to-point spring-damper, ``k`` N/m, ``c`` N*s/m, along the line a_at -> b_at."""
    name: str
    a: str
    b: str
    a_at: Vec3
    b_at: Vec3
    k: float
    c: float
    source: str = ""


@dataclass(frozen=True)
class Wire:
    """The drive wire (eq. 4.5/4.9): k = stiffness_coefficient/L (N/m), c = damping_coefficient/sqrt(L)."""
    name: str
    a: str
    a_at: Vec3
    b: str
    length: float                  # m
    stiffness_coefficient: float   # N   (k*L)
    damping_coefficient: float     # N*s/m^0.5
    preload: float                 # N, tension in the static configuration
    source: str = ""

    @property
    def k(self) -> float:
        return self.stiffness_coefficient / self.length

    @property
    def c(self) -> float:
        return self.damping_coefficient / self.length ** 0.5


@dataclass(frozen=True)
class Chamber:
    """Brake pressure force: ``force`` N on ``a`` along ``direction``, reaction on ``b``.

    ``pressure`` (Pa) and ``piston_radius`` (m), when the file gives them: the brake pressure the
    pipe transducer reads at ``force`` and the piston it acts on. They turn an operating pressure
    into a chamber force (:meth:`force_at`) and a force into the pressure channel (:meth:`reading`).
    """
    name: str
    a: str
    b: str
    direction: Vec3
    force: float
    source: str = ""
    pressure: float | None = None
    piston_radius: float | None = None

    @property
    def area(self) -> float | None:
        """m^2 the pressure acts on: pi r_p^2 from ``piston_radius``, else force / pressure, else None."""
        if self.piston_radius is not None:
            return math.pi * self.piston_radius ** 2
        if self.pressure is not None:
            return self.force / self.pressure
        return None

    def force_at(self, pressure: float) -> float:
        """N: the chamber force at brake ``pressure`` Pa (``pressure * area``); InputError without an area."""
        from core.errors import InputError

        if self.area is None:
            raise InputError(f"chamber '{self.name}'", "needs piston_radius (or pressure) to turn a brake pressure "
                             "into a force", None, 'add piston_radius = "30 mm" to [chamber]', self.source)
        return float(pressure * self.area)

    def reading(self) -> float | None:
        """Pa: what the pipe transducer reads: ``pressure`` when known, else force / (pi r_p^2), else None.

        Setting ``chamber.force`` scales a known ``pressure`` with it (:mod:`model.rig.spec.params`);
        an effect that changes the force on the piston but not the pipe pressure (a calibration error)
        leaves the reading alone."""
        if self.pressure is not None:
            return float(self.pressure)
        return None if self.piston_radius is None else float(self.force / (math.pi * self.piston_radius ** 2))


@dataclass(frozen=True)
class Drive:
    joint: str
    speed: float     # m/s
    source: str = ""


@dataclass(frozen=True)
class Contact:
    """Pad-disc contact at ``at`` (m); ``normal`` points from the pad into the disc."""
    name: str
    label: str
    pad: str
    disc: str
    at: Vec3
    normal: Vec3
    source: str = ""


@dataclass(frozen=True)
class ContactLaw:
    """Eq. (5.1): F_n = k*delta^e - c_max*step(delta, 0, 0, d, 1)*d(delta)/dt; k in N/m^e.

    ``tangential_stiffness`` (N/m per pad and in-plane direction) and ``tangential_damping`` (N*s/m):
    the pad's stick compliance (friction-layer shear + contact asperities), in series with the
    friction interface; ``inf`` = a rigid lock (the ADAMS stick limit). Used by the statics (pad load
    split), the stick-state matrices and the switch-law simulation (an elasto-plastic stick: spring
    until |F| = mu_s N, Coulomb slip after, re-stick with the force continuous)."""
    k: float
    exponent: float
    c_max: float          # N*s/m
    penetration_depth: float   # m
    source: str = ""
    tangential_stiffness: float = float("inf")
    tangential_damping: float = 0.0

    @property
    def compliant_stick(self) -> bool:
        return math.isfinite(self.tangential_stiffness)


@dataclass(frozen=True)
class Friction:
    """Eq. (5.2) parameters and the slip-state linearisation speed ``slip_speed`` (m/s)."""
    law: str
    mu_s: float
    mu_d: float
    v_s: float
    v_d: float
    slip_speed: float
    source: str = ""


@dataclass(frozen=True)
class Sensor:
    """Triaxial accelerometer: ``body`` endpoint, point ``at`` (m), measuring axes (rows, unit vectors)."""
    name: str
    placement: str
    signals: str
    body: str
    at: Vec3
    axes: tuple[Vec3, Vec3, Vec3] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    source: str = ""


@dataclass(frozen=True)
class RigSpec:
    name: str
    path: str
    materials: dict
    rigid: dict
    flex: dict
    joints: dict
    bushings: dict
    bushing_sets: dict          # set name -> {bushing name -> BushingValues}
    springs: dict
    wire: Wire
    chamber: Chamber
    drive: Drive
    contacts: dict
    contact_law: ContactLaw
    friction: Friction
    sensors: dict
    bushing_set: str = "nominal"   # the active set
    notes: tuple[str, ...] = field(default=())

    def bushing_values(self, name: str) -> BushingValues:
        return self.bushing_sets[self.bushing_set][name]

    def endpoint_position(self, endpoint: str) -> Vec3 | None:
        """Default position of an endpoint: a flexible node's position, else ``None``."""
        if "." in endpoint:
            body, node = endpoint.split(".", 1)
            return self.flex[body].node(node)
        return None
