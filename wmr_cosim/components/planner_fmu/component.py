"""The planner component: reference trajectory (10) and outer loop (3)-(6), off-line or on-line.

Off-line (``online = 0``, the paper's): the reference is computed ahead from the fixed obstacles.
On-line (``online = 1``, the Intelligent Space, docs/intelligent_space.md): each sample moves the
reference along the field of the fixed obstacles and the first ``n_people`` people of the inputs
``person<i>_*``, at their measured and predicted positions.
"""

import math

from ...core import paper_case
from ...core.errors import require_integer_range
from ...core.online_planner import MAX_PREDICTION_POINTS, OnlineOuterLoop, OnlineParameters
from ...core.pedestrians import MAX_PEOPLE
from ...core.planner import INCREMENT_BACKWARD, OuterLoop, PlannerParameters
from ...core.potential_field import Source
from ..interface import Block, Component, integer_parameter, parameter, real_input, real_output

__all__ = ["COMPONENT", "PlannerBlock", "MAX_OBSTACLES"]

ONLINE = OnlineParameters()  # the on-line defaults (the scenario's, core.intelligent_space.ONLINE, are set by its SSP)

# Stop time of the FMU's DefaultExperiment, for a host that runs it alone: the robot standing at the start while the reference sets off along the field and the outer loop (3)-(6) asks it to follow (past about 250 s the tracking error exceeds max_tracking_error).
_STOP_TIME = 200.0
MAX_OBSTACLES = 8
_DESCRIPTION = (
    "Planner of Fig. 3: the reference trajectory follows the unit direction of an artificial "
    "potential field (8)-(10) at the reference speed; the outer loop CB-xp, CB-yp (3), (4) and the "
    "blocks (5), (6) give the references v_r and theta_r of the inner loops. Samples its inputs at "
    "the start of each communication step; a step of N h takes N samples with the inputs held, "
    "other steps are refused. Stops with an error when the "
    "tracking error exceeds max_tracking_error (the outer loop diverged). With online = 1 the "
    "reference is computed at each sample in the field of the obstacles and the people of the "
    "inputs person<i>_x, _y, _vx, _vy (i <= n_people), at their measured and predicted positions."
)


def _obstacle_slots():
    slots = []
    for j in range(1, MAX_OBSTACLES + 1):
        ob = paper_case.OBSTACLES[j - 1] if j <= len(paper_case.OBSTACLES) else Source(0.0, 0.0, 0.0)
        slots += [
            parameter(f"obs{j}_x", ob.x, "m", f"x of obstacle {j} (used when n_obstacles >= {j})"),
            parameter(f"obs{j}_y", ob.y, "m", f"y of obstacle {j}"),
            parameter(f"obs{j}_q", ob.q, "m2/s", f"strength of obstacle {j}, > 0 (repulsive)"),
        ]
    return tuple(slots)


def _person_inputs():
    inputs = []
    for i in range(1, MAX_PEOPLE + 1):
        inputs += [
            real_input(f"person{i}_x", 0.0, "m", f"position x of person {i} (read on-line when n_people >= {i})"),
            real_input(f"person{i}_y", 0.0, "m", f"position y of person {i}"),
            real_input(f"person{i}_vx", 0.0, "m/s", f"velocity x of person {i}, for the prediction"),
            real_input(f"person{i}_vy", 0.0, "m/s", f"velocity y of person {i}"),
        ]
    return tuple(inputs)


_VARIABLES = (
    real_input("x", paper_case.START[0], "m", "robot position x, from the plant"),
    real_input("y", paper_case.START[1], "m", "robot position y, from the plant"),
    real_input("theta", paper_case.initial_heading(), "rad", "robot heading, from the plant (unwraps theta_r)"),
    real_output("x_r", "m", "reference position x_r,k", "discrete"),
    real_output("y_r", "m", "reference position y_r,k", "discrete"),
    real_output("v_r", "m/s", "reference of the velocity loop (5)", "discrete"),
    real_output("theta_r", "rad", "reference of the angle loop (6), on the branch nearest theta", "discrete"),
    real_output("e_x", "m", "tracking error e_x = x_r - x", "discrete"),
    real_output("e_y", "m", "tracking error e_y = y_r - y", "discrete"),
    parameter("x_start", paper_case.START[0], "m", "start of the reference trajectory, x"),
    parameter("y_start", paper_case.START[1], "m", "start of the reference trajectory, y"),
    parameter("x_goal", paper_case.GOAL.x, "m", "goal, x"),
    parameter("y_goal", paper_case.GOAL.y, "m", "goal, y"),
    parameter("q_goal", paper_case.GOAL.q, "m2/s", "strength of the goal, < 0 (attractive)"),
    parameter("speed", paper_case.SPEED, "m/s", "reference speed V along the field (10), > 0"),
    parameter("eps_x", paper_case.EPS, "m", "largest accepted |e_x| before the correction branch of (3), > 0"),
    parameter("eps_y", paper_case.EPS, "m", "largest accepted |e_y| before the correction branch of (4), > 0"),
    parameter("h", paper_case.H, "s", "sampling period, > 0; the communication step must be a whole multiple of it"),
    parameter("max_tracking_error", paper_case.MAX_TRACKING_ERROR, "m",
              "the run stops with an error when sqrt(e_x^2 + e_y^2) exceeds this, > 0"),
    integer_parameter("increment", INCREMENT_BACKWARD, 0, 1,
                      "reference increment in (3), (4): 0 x_r,k - x_r,k-1; 1 x_r,k+1 - x_r,k"),
    integer_parameter("n_obstacles", len(paper_case.OBSTACLES), 0, MAX_OBSTACLES, "number of obstacle slots used"),
    integer_parameter("online", 0, 0, 1, "0: the reference computed off-line (the paper); 1: on-line among people"),
    integer_parameter("n_people", 0, 0, MAX_PEOPLE, "on-line: number of person inputs read"),
    integer_parameter("person_model", ONLINE.person_model, 0, 1,
                      "on-line: a person is 1 a circle of radius person_radius in the field, 0 a source of strength person_q"),
    parameter("person_radius", ONLINE.person_radius, "m", "on-line: radius a of a person's circle, > 0"),
    parameter("person_q", ONLINE.person_q, "m2/s", "on-line: strength of a person's source, > 0"),
    parameter("horizon", ONLINE.horizon, "s", "on-line: how far ahead the people's motion is predicted, >= 0"),
    integer_parameter("prediction_points", ONLINE.prediction_points, 0, MAX_PREDICTION_POINTS,
                      "on-line: predicted positions per person besides the measured one"),
) + _person_inputs() + _obstacle_slots()



class PlannerBlock(Block):
    """:class:`~wmr_cosim.core.planner.OuterLoop`: samples x, y, theta, outputs x_r, y_r, v_r, theta_r, e_x, e_y."""

    # The tracking error before the first sample is that of the start of the reference (a parameter) and the
    # robot's position at the end of initialization.
    initial_dependencies = {"e_x": ("x",), "e_y": ("y",)}

    @staticmethod
    def core(values):
        """:class:`PlannerParameters` from parameter values (validates them)."""
        n = require_integer_range("n_obstacles", values["n_obstacles"], 0, MAX_OBSTACLES)
        obstacles = tuple(
            Source(values[f"obs{j}_x"], values[f"obs{j}_y"], values[f"obs{j}_q"]) for j in range(1, n + 1)
        )
        return PlannerParameters(
            x_start=values["x_start"], y_start=values["y_start"], x_goal=values["x_goal"], y_goal=values["y_goal"],
            q_goal=values["q_goal"], speed=values["speed"], eps_x=values["eps_x"], eps_y=values["eps_y"],
            h=values["h"], max_tracking_error=values["max_tracking_error"], obstacles=obstacles,
            increment=int(values["increment"]),
        )

    @staticmethod
    def online_parameters(values):
        """:class:`OnlineParameters` from parameter values (validates them)."""
        return OnlineParameters(person_model=int(values["person_model"]), person_radius=values["person_radius"],
                                person_q=values["person_q"], horizon=values["horizon"],
                                prediction_points=int(values["prediction_points"]))

    @staticmethod
    def preview(values):
        return {"x_r": float(values["x_start"]), "y_r": float(values["y_start"])}

    @staticmethod
    def unused_inputs(values):
        read = int(values["n_people"]) if int(values["online"]) else 0
        return tuple(f"person{i}_{q}" for i in range(read + 1, MAX_PEOPLE + 1) for q in ("x", "y", "vx", "vy"))

    def __init__(self, values, start_time):
        params = self.core(values)
        self.online = require_integer_range("online", values["online"], 0, 1)
        self.n_people = require_integer_range("n_people", values["n_people"], 0, MAX_PEOPLE)
        if self.online:
            self.loop = loop = OnlineOuterLoop(params, self.online_parameters(values))
        else:
            self.loop = loop = OuterLoop(params)  # the reference off-line, as in the paper: see expect
        loop.initialize(values["x"], values["y"], values["theta"])
        self.sampling_period = params.h

    def expect(self, start_time, stop_time):
        # The reference ahead for the samples of the run (and the one after, for increment = 1); the
        # stepping loop then only reads it.  Unasked, or beyond, it is computed as the samples come:
        # the same numbers, one sample at a time.
        h = self.sampling_period
        self.loop.precompute(max(0, math.ceil((stop_time - start_time) / h * (1.0 + 1e-9))) + 2)

    def outputs(self):
        loop = self.loop
        return loop.x_r, loop.y_r, loop.v_r, loop.theta_r, loop.e_x, loop.e_y

    def sample(self, t, inputs):
        x, y, theta = inputs[0], inputs[1], inputs[2]
        if self.online:
            people = tuple(inputs[3 + 4 * i:7 + 4 * i] for i in range(self.n_people))
            return self.loop.step(t, x, y, theta, people)
        return self.loop.step(t, x, y, theta)

    def get_state(self):
        state = self.loop.get_state()
        if self.online:  # numbers and lists only, in a fixed order
            return (tuple(state["outer_loop"]), tuple(state["reference"]))
        return state

    def set_state(self, state):
        if self.online:
            state = {"outer_loop": state[0], "reference": state[1]}
        self.loop.set_state(state)


COMPONENT = Component("planner", _DESCRIPTION, _VARIABLES, PlannerBlock, _STOP_TIME, sampled=True)
