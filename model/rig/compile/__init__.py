"""Spec -> frozen numeric model: beam FE + Craig-Bampton bodies (:mod:`.fe`, :mod:`.craig_bampton`),
assembly and constraints (:mod:`.assemble`), statics and stick/slip matrices (:mod:`.pipeline`),
break-away checks (:mod:`.statics`)."""
from model.rig.compile.pipeline import (ContactDescriptor, DriveDescriptor, LinearState, RigModel, StaticState,
                                        Structure, compile_rig, compile_structure, finish, structure_paths)

__all__ = ["ContactDescriptor", "DriveDescriptor", "LinearState", "RigModel", "StaticState", "Structure",
           "compile_rig", "compile_structure", "finish", "structure_paths"]
