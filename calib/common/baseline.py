"""The one baseline model setting that calibration, generation and diagnosis start from (issue 17).

Every command and model that runs the rig without being told otherwise takes these values from
:data:`BASELINE`: ``calib data generate RIG`` and ``calib simulate`` (:mod:`calib.tasks.simulation`), the
rig calibration model of a study (:mod:`calib.models.rig`, its dataset features
:mod:`calib.models.rig_dataset`), and ``calib diagnose`` (:mod:`calib.gap.inputs`, the runs of
:mod:`calib.gap.jobs`). A dataset generated with every default and diagnosed with every default
therefore compares the model with itself (``tests/calib/test_baseline.py``).

Why these values:

- ``rig = "thesis"``: the packaged rig file (``model/rigs/thesis_rig.toml``);
- ``bushings = "nominal"``: Table 5.4, the rig file's own values and what every shipped rig study
  starts from (``studies/rig_4mms_8bar.toml``, ``studies/walkthrough_rig.toml``). Table 6.2
  (``thesis-calibrated``) is the thesis's calibration result: a calibration's answer, not a start;
- ``friction = "switch"``: the switch law's exact closed-form path (eq. 2.4), ~50x faster than
  eq. 5.2 on CVODES and the law the diagnosis identifies effects on (eq. 5.2's viscous stick makes
  the stick modes move with the operating point, docs/gap_diagnosis.md). ``--friction adams`` stays
  available everywhere;
- ``cutoff_hz = 400``: the modal truncation of the free state in a driven run (moving it to 800 Hz
  moves the lightly damped stick modes by < 0.015 %, tests/calib/gap/test_compare.py);
- ``duration_s = 6`` at ``sample_rate_hz = 12500``: the record length of a generated dataset, of a
  study's dataset features and of the diagnosis' simulated datasets (12.5 kHz: Appendix C).

A dataset written by the rig simulation names its setting in its provenance (``rig``, ``bushings``,
``friction``, ``cutoff``); :func:`provenance_warnings` says, one line per dataset, where that setting
differs from the one a diagnosis uses. A measured dataset has no such provenance and gets none.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

# the provenance keys of a simulated dataset that name its model setting (calib.data.rig_sim.trajectory_dataset)
SETTING_KEYS = ("rig", "bushings", "friction", "cutoff")


@dataclass(frozen=True)
class ModelBaseline:
    """rig : rig file or packaged name; bushings : bushing set of the rig file; friction : law of the
    driven runs (``switch`` | ``adams`` | ``regularized``); cutoff_hz : Hz, modal truncation of the
    free state; duration_s : s, record length; sample_rate_hz : Hz; pads : ``separate`` | ``combined``."""

    rig: str = "thesis"
    bushings: str = "nominal"
    friction: str = "switch"
    cutoff_hz: float = 400.0
    duration_s: float = 6.0
    sample_rate_hz: float = 12_500.0
    pads: str = "separate"

    def to_dict(self) -> dict:
        """JSON-ready, SI (keys say the unit)."""
        return asdict(self)

    def text(self) -> str:
        """One line for people: ``rig thesis, bushings nominal (Table 5.4), friction switch, cut-off 400 Hz, 6 s records``."""
        sets = {"nominal": " (Table 5.4)", "thesis-calibrated": " (Table 6.2)"}
        return (f"rig {self.rig}, bushings {self.bushings}{sets.get(self.bushings, '')}, friction {self.friction}, "
                f"cut-off {self.cutoff_hz:g} Hz, {self.duration_s:g} s records at {self.sample_rate_hz / 1e3:g} kHz")


BASELINE = ModelBaseline()


def setting_provenance(rig_path: str, bushings: str, friction: str, cutoff_hz: float | None) -> dict:
    """The provenance strings a simulated dataset carries about its model setting (:data:`SETTING_KEYS`)."""
    out = {"rig": str(rig_path), "bushings": str(bushings), "friction": str(friction)}
    if cutoff_hz is not None:
        out["cutoff"] = f"{float(cutoff_hz)!r} Hz"
    return out


def _same_rig(a: str, b: str) -> bool:
    from core.errors import CalibError
    from model.rig.spec.load import resolve_rig

    try:
        return Path(resolve_rig(a)).resolve() == Path(resolve_rig(b)).resolve()
    except (CalibError, OSError):   # a rig file that moved: compare what is written
        return str(a) == str(b)


def setting_differences(provenance: dict, *, rig: str, bushings: str, friction: str, cutoff_hz: float) -> list:
    """[(key, dataset's value, diagnosis's value)] where a dataset's provenance names another model
    setting than ``rig``/``bushings``/``friction``/``cutoff_hz``; keys it does not name are not compared."""
    from core.errors import CalibError
    from core.units import to_si

    out = []
    if "rig" in provenance and not _same_rig(provenance["rig"], rig):
        out.append(("rig", provenance["rig"], rig))
    if "bushings" in provenance and provenance["bushings"] != bushings:
        out.append(("bushings", provenance["bushings"], bushings))
    if "friction" in provenance and provenance["friction"] != friction:
        out.append(("friction", provenance["friction"], friction))
    if "cutoff" in provenance:
        try:
            c = to_si(provenance["cutoff"], "Hz", element="provenance.cutoff")
        except CalibError:   # written by hand, not by the simulation: not compared
            c = None
        if c is not None and not math.isclose(c, cutoff_hz, rel_tol=1e-9):
            out.append(("cutoff", f"{c:g} Hz", f"{cutoff_hz:g} Hz"))
    return out


def provenance_warnings(datasets: dict, *, rig: str, bushings: str, friction: str, cutoff_hz: float) -> list:
    """One line per dataset ({path: provenance dict}) whose provenance names another model setting:
    ``dataset D was simulated with bushings thesis-calibrated, friction adams; this diagnosis uses
    bushings nominal, friction switch``."""
    out = []
    for path, prov in datasets.items():
        diff = setting_differences(prov, rig=rig, bushings=bushings, friction=friction, cutoff_hz=cutoff_hz)
        if diff:
            theirs = ", ".join(f"{k} {a}" for k, a, _ in diff)
            ours = ", ".join(f"{k} {b}" for k, _, b in diff)
            match = " ".join(f"--{k} {a}" for k, a, _ in diff if k in ("rig", "bushings", "friction"))
            fix = f"; give {match} if the model should match the data's" if match else ""
            out.append(f"dataset {path} was simulated with {theirs}; this diagnosis uses {ours}{fix}")
    return out
