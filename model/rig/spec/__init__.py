"""The rig description: frozen, validated data (:mod:`.types`), loaded from a TOML file
(:mod:`.load`) and addressed by readable parameter paths (:mod:`.params`)."""
from model.rig.spec.load import load_rig, packaged_rig
from model.rig.spec.params import get_parameter, parameter_paths, with_values
from model.rig.spec.types import RigSpec

__all__ = ["RigSpec", "get_parameter", "load_rig", "packaged_rig", "parameter_paths", "with_values"]
