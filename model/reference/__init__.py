"""The thesis's reference stick-slip models (SDOF mass on belt, 3-DOF drivetrain)."""
from model.reference.models import (
    SDOF_CASE_A_FRICTION,
    SDOF_CASE_A_SWITCH,
    SDOF_CASE_B_FRICTION,
    THESIS_3DOF_FRICTION,
    SdofParameters,
    ThreeDofParameters,
    drive_force,
    sdof_system,
    three_dof_system,
    with_overrides,
)
from model.reference.system import LinearFrictionSystem, SolverCheck, SolverRun, Trajectory

__all__ = ["SDOF_CASE_A_FRICTION", "SDOF_CASE_A_SWITCH", "SDOF_CASE_B_FRICTION", "THESIS_3DOF_FRICTION",
           "SdofParameters", "ThreeDofParameters", "drive_force", "sdof_system", "three_dof_system",
           "with_overrides", "LinearFrictionSystem", "SolverCheck", "SolverRun", "Trajectory"]
