"""Reference case of the plant FMU: model (1) driven by piecewise-constant inputs."""

from ...core.plant import WheeledMobileRobot
from ..reference import ReferenceCase, default_core, piecewise_inputs, sample_time


def reference_case():
    """Model (1) driven by piecewise-constant u1, u2, d1, d2 over 20 s."""
    h, n = 0.1, 200
    params, state = default_core("plant")
    schedules = (
        ((0, 0.2), (50, -0.1), (120, 0.0), (160, 0.3)),  # u1: accelerate, brake, coast, accelerate
        ((20, 0.3), (80, -0.5), (120, 0.2), (160, 0.0)),  # u2: turn left, right, left
        ((50, 0.05), (120, 0.0)),  # d1
        ((80, 0.1), (120, -0.1), (160, 0.0)),  # d2
    )
    held, in_rows = piecewise_inputs(n, h, schedules)
    robot = WheeledMobileRobot(params, state)
    out_rows = [(0.0,) + tuple(robot.state)]
    for k in range(n):
        out_rows.append((sample_time(k + 1, h),) + tuple(robot.advance(*held[k], h)))  # inputs held over the step
    return ReferenceCase("wmr_plant", 0.0, sample_time(n, h), h, (("u1", "u2", "d1", "d2"), in_rows),
                         (("x", "y", "theta", "v", "a_v", "omega"), out_rows))
