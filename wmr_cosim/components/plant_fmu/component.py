"""The plant component: model (1) of the wheeled mobile robot, inputs held over a step."""

from ...core import paper_case
from ...core.plant import PlantParameters, PlantState, WheeledMobileRobot
from ..interface import Block, Component, StepRefused, parameter, real_input, real_output

__all__ = ["COMPONENT", "PlantBlock", "INITIAL_STATE"]

# Stop time of the FMU's DefaultExperiment, for a host that runs it alone: a minute with the inputs at their start values: the robot sets off on a widening turn.
_STOP_TIME = 60.0
_DESCRIPTION = (
    "Simplified dynamic model (1) of a wheeled mobile robot with two degrees of freedom: "
    "kinematics plus H_p(s) = k_p / (s (1 + T_sigma s)) from u1 to v and from u2 to theta. "
    "Inputs are held over a communication step of any length; integration is exact for "
    "v, a_v, theta, omega and by Gauss-Legendre quadrature for x, y."
)

# Initial-state parameter -> the output it sets.
INITIAL_STATE = {"x0": "x", "y0": "y", "theta0": "theta", "v0": "v", "a_v0": "a_v", "omega0": "omega"}

_VARIABLES = (
    real_input("u1", 0.01, "1", "control signal of the velocity loop, from C-1"),
    real_input("u2", 0.002, "1", "control signal of the angle loop, from C-2"),
    real_input("d1", 0.0, "1", "disturbance input added to u1 (contact with the Intelligent Space)"),
    real_input("d2", 0.0, "1", "disturbance input added to u2"),
    real_output("x", "m", "x coordinate of the centre of the rear axle", "continuous"),
    real_output("y", "m", "y coordinate of the centre of the rear axle", "continuous"),
    real_output("theta", "rad", "heading: angle between the heading direction and the x axis", "continuous"),
    real_output("v", "m/s", "forward velocity", "continuous"),
    real_output("a_v", "m/s2", "forward acceleration", "continuous"),
    real_output("omega", "rad/s", "angular velocity", "continuous"),
    parameter("k_p1", paper_case.K_P, "m/s2", "gain of the velocity sub-system H_p1 (2)"),
    parameter("k_p2", paper_case.K_P, "rad/s", "gain of the angle sub-system H_p2 (2)"),
    parameter("T_sigma1", paper_case.T_SIGMA, "s", "time constant of the velocity sub-system, > 0"),
    parameter("T_sigma2", paper_case.T_SIGMA, "s", "time constant of the angle sub-system, > 0"),
    parameter("x0", paper_case.START[0], "m", "initial x"),
    parameter("y0", paper_case.START[1], "m", "initial y"),
    parameter("theta0", paper_case.initial_heading(), "rad", "initial heading (default: along the field at the start)"),
    parameter("v0", 0.0, "m/s", "initial forward velocity"),
    parameter("a_v0", 0.0, "m/s2", "initial forward acceleration"),
    parameter("omega0", 0.0, "rad/s", "initial angular velocity"),
)



class PlantBlock(Block):
    """:class:`~wmr_cosim.core.plant.WheeledMobileRobot` with inputs (u1, u2, d1, d2) held over a step."""

    @staticmethod
    def core(values):
        """``(PlantParameters, PlantState)`` from parameter values."""
        params = PlantParameters(values["k_p1"], values["k_p2"], values["T_sigma1"], values["T_sigma2"])
        state = PlantState(*(float(values[name]) for name in INITIAL_STATE))
        return params, state

    @staticmethod
    def preview(values):
        # The outputs show the initial state as soon as it is set.
        return {output: float(values[param]) for param, output in INITIAL_STATE.items()}

    def __init__(self, values, start_time):
        self.robot = WheeledMobileRobot(*self.core(values))

    def outputs(self):
        return self.robot.state

    def advance(self, t, h, inputs):
        if not h > 0.0:
            raise StepRefused(f"communication step {h!r} s is not allowed: it must be > 0")
        return self.robot.advance(*inputs, h)

    def get_state(self):
        return self.robot.get_state()

    def set_state(self, state):
        self.robot.set_state(state)


COMPONENT = Component("plant", _DESCRIPTION, _VARIABLES, PlantBlock, _STOP_TIME, sampled=False)
