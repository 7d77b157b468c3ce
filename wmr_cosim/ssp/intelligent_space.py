"""The paper case in its Intelligent Space as an SSP (docs/intelligent_space.md).

Fig. 3 with camera positioning between the plant and the planner (the outer loop (3)-(6) runs
on the measured pose; the inner loops keep the robot's own v and theta), two people walking
across the paper's path, and the planner on-line among them; ``--set planner.online=0`` gives the paper's
off-line planner in the same space.  The scenario's values come from
:mod:`wmr_cosim.core.intelligent_space` (:data:`~wmr_cosim.core.intelligent_space.POSITIONING`,
:data:`~wmr_cosim.core.intelligent_space.PEOPLE`).
"""

from ..components.is_positioning_fmu.component import parameter_values as positioning_values
from ..components.pedestrians_fmu.component import parameter_values as people_values
from ..core import paper_case
from ..core.intelligent_space import ONLINE, PEOPLE, POSITIONING, STOP_TIME
from . import paper_case as fig3
from .systems import SystemDeclaration, system_structure, write_system

__all__ = ["SSP_NAME", "ELEMENTS", "CONNECTIONS", "INTELLIGENT_SPACE", "intelligent_space_structure",
           "write_intelligent_space"]

SSP_NAME = "intelligent_space.ssp"

ELEMENTS = {
    "planner": ("planner", "on-line reference among the people (10) and outer loop (3)-(6) on the measured pose",
                {"online": 1, "n_people": len(PEOPLE), "person_model": ONLINE.person_model,
                 "person_radius": ONLINE.person_radius, "person_q": ONLINE.person_q, "horizon": ONLINE.horizon,
                 "prediction_points": ONLINE.prediction_points}),
    **{name: element for name, element in fig3.ELEMENTS.items() if name != "planner"},
    "is_positioning": ("is_positioning", "camera positioning of the space, odometry when the link is lost",
                       positioning_values(POSITIONING)),
    "pedestrians": ("pedestrians", "two people walking across the robot's path", people_values(PEOPLE)),
}

_MEASURED = {"x": "x_m", "y": "y_m", "theta": "theta_m"}

CONNECTIONS = tuple(
    c for c in fig3.CONNECTIONS if not (c[0] == "plant" and c[2] == "planner")
) + tuple(("plant", q, "is_positioning", q) for q in ("x", "y", "theta", "v", "omega")) + tuple(
    ("is_positioning", measured, "planner", q) for q, measured in _MEASURED.items()
) + tuple(
    ("pedestrians", f"p{i}_{q}", "planner", f"person{i}_{q}") for i in range(1, len(PEOPLE) + 1)
    for q in ("x", "y", "vx", "vy")
)

INTELLIGENT_SPACE = SystemDeclaration(
    ssp_name=SSP_NAME,
    name="intelligent_space",
    system_name="wmr_intelligent_space",
    description="The paper's tracking control in an Intelligent Space: camera positioning, people, on-line planning",
    elements=ELEMENTS,
    connections=CONNECTIONS,
    stop_time=STOP_TIME,
    step_size=paper_case.H,
)


def intelligent_space_structure():
    """The :class:`SystemStructure` of the scenario."""
    return system_structure(INTELLIGENT_SPACE)


def write_intelligent_space(out_dir, force=False, fmi=2):
    """Write ``out_dir/intelligent_space.ssp`` over the FMI ``fmi`` FMUs built in ``out_dir``, unless up to date
    (SSP 1.0 over FMI 2.0, SSP 2.0 over FMI 3.0)."""
    return write_system(INTELLIGENT_SPACE, out_dir, force, fmi)
