"""Reference case of the planner FMU: the paper case's pose, pushed off the reference for a second."""

from ...core.closed_loop import paper_case_setup, simulate_closed_loop
from ...core.planner import OuterLoop
from ..reference import ReferenceCase, default_core, piecewise_inputs, sample_time
from ..registry import COMPONENTS


def reference_case():
    """The planner on the robot's pose of the paper case, pushed 0.3 m in x from 20 s to 21 s."""
    params = default_core("planner")
    h, n = params.h, 300
    _, loop = simulate_closed_loop(paper_case_setup(), stop_time=sample_time(n, h), step=h)
    pose = list(zip(loop["plant.x"], loop["plant.y"], loop["plant.theta"]))
    push = ((200, 0.3), (210, 0.0))  # |e_x| > eps_x: the correction branch e_x / h of (3)
    held, in_rows = piecewise_inputs(n, h, (push, (), ()), base=lambda k: pose[k])
    planner = OuterLoop(params)
    planner.initialize(*held[0])
    names = ("x_r", "y_r", "v_r", "theta_r", "e_x", "e_y")
    out_rows = [(0.0,) + tuple(getattr(planner, name) for name in names)]
    for k in range(n):
        out_rows.append((sample_time(k + 1, h),) + tuple(planner.step(sample_time(k, h), *held[k])))
    # The person inputs (read on-line only) are in the input file too, at their start value 0.
    people = COMPONENTS["planner"].inputs[3:]
    in_rows = [row + (0.0,) * len(people) for row in in_rows]
    return ReferenceCase("wmr_planner", 0.0, sample_time(n, h), h, (("x", "y", "theta") + people, in_rows),
                         (names, out_rows))
