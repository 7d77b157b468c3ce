"""The system of Fig. 3 as an SSP: five elements of four FMU types, with the values of the paper case.

Every parameter is bound to the start value its component's declaration gives it (the
values of :mod:`wmr_cosim.core.paper_case`, docs/cosimulation.md) unless :data:`ELEMENTS`
sets another; :mod:`.systems` says how a system is written.  The default experiment is the
paper's, t in [0, 1200] s, stepped at the sampling period h = 0.1 s with Gauss-Seidel (the
orchestrator derives the order from the connections: planner, controllers, plant).
"""

from ..core import paper_case
from .systems import PARAMETER_SET, SystemDeclaration, system_structure, write_system

__all__ = ["SSP_NAME", "PARAMETER_SET", "ELEMENTS", "CONNECTIONS", "PAPER_CASE", "paper_case_structure",
           "write_paper_case"]

SSP_NAME = "paper_case.ssp"

# Element name -> (component, description, parameter values other than the component's start values),
# in the order of the SSD.
ELEMENTS = {
    "planner": ("planner", "potential-field reference trajectory (10) and outer loop (3)-(6)", {}),
    "pifc_v": ("pifc", "C-1: PI-fuzzy controller with reference filter, velocity loop", {"B_e": paper_case.B_E1}),
    "pifc_theta": ("pifc", "C-2: PI-fuzzy controller with reference filter, angle loop", {"B_e": paper_case.B_E2}),
    "plant": ("plant", "wheeled mobile robot, model (1)", {}),
    "disturbance": ("disturbance", "disturbance inputs d1, d2 (20)", {}),
}

# The signal flow of Fig. 3: (from element, output, to element, input).
CONNECTIONS = (
    ("plant", "x", "planner", "x"),
    ("plant", "y", "planner", "y"),
    ("plant", "theta", "planner", "theta"),
    ("planner", "v_r", "pifc_v", "r"),
    ("plant", "v", "pifc_v", "y"),
    ("planner", "theta_r", "pifc_theta", "r"),
    ("plant", "theta", "pifc_theta", "y"),
    ("pifc_v", "u", "plant", "u1"),
    ("pifc_theta", "u", "plant", "u2"),
    ("disturbance", "d1", "plant", "d1"),
    ("disturbance", "d2", "plant", "d2"),
)


PAPER_CASE = SystemDeclaration(
    ssp_name=SSP_NAME,
    name="paper_case",
    system_name="wmr_tracking",
    description="PI-fuzzy tracking control of a wheeled mobile robot (Fig. 3 of the paper)",
    elements=ELEMENTS,
    connections=CONNECTIONS,
    stop_time=paper_case.STOP_TIME,
    step_size=paper_case.H,
)


def paper_case_structure():
    """The :class:`SystemStructure` of Fig. 3 with the values of the paper case (docs/cosimulation.md)."""
    return system_structure(PAPER_CASE)


def write_paper_case(out_dir, force=False, fmi=2):
    """Write ``out_dir/paper_case.ssp`` holding the FMI ``fmi`` FMUs built in ``out_dir``, unless up to date
    (:func:`wmr_cosim.ssp.systems.write_system`: SSP 1.0 over FMI 2.0, SSP 2.0 over FMI 3.0)."""
    return write_system(PAPER_CASE, out_dir, force, fmi)
