"""Driven stick-slip time simulation of a compiled rig: reduction (:mod:`.reduce`), smooth laws
(:mod:`.smooth`), the event-driven switch law (:mod:`.switch`), the front door :func:`simulate_rig`
(:mod:`.simulate`), its results (:mod:`.result`) and analyses of a run (:mod:`.analysis`)."""
from model.rig.sim.result import RigTrajectory, SolverOutput
from model.rig.sim.simulate import simulate_rig

__all__ = ["RigTrajectory", "SolverOutput", "simulate_rig"]
