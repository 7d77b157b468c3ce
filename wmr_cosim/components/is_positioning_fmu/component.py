"""The camera positioning component of the Intelligent Space (docs/intelligent_space.md).

Between the plant and the planner: it takes the robot's true pose (and v, omega for the
odometry) and gives the estimate the space's cameras deliver, with their period, latency,
resolution and noise, and link losses over given intervals and/or at random; while the link is
lost, on-board odometry (or, without it, the last frame, flagged invalid).  Its defaults are the
cameras of the scenario (:data:`wmr_cosim.core.intelligent_space.POSITIONING`) with the link lost
from 30 s to 40 s and no odometry, so that a host running it alone sees every output move; the
scenario's SSP sets the scenario's values.
"""

from dataclasses import replace

from ...core.intelligent_space import POSITIONING
from ...core.positioning import MAX_LATENCY, MAX_LOSS_INTERVALS, CameraPositioning, PositioningParameters
from ..interface import Block, Component, integer_parameter, parameter, real_input, real_output

__all__ = ["COMPONENT", "PositioningBlock", "parameter_values"]

# Stop time of the FMU's DefaultExperiment, for a host that runs it alone: 50 s of the estimate of a robot
# standing at the inputs' start pose (frames, latency, noise), the link lost from 30 s to 40 s.  A whole
# multiple of 500 h, as the PI-FC's (the FMU Compliance Checker's step with no option is stopTime / 500).
_STOP_TIME = 50.0
_DEFAULTS = replace(POSITIONING, loss_intervals=((30.0, 40.0),), odometry_fallback=0)
_DESCRIPTION = (
    "Camera positioning of the Intelligent Space: frames every camera_period (a whole multiple of h) "
    "arriving latency frames late, quantized and with seeded Gaussian noise; link losses over up to "
    f"{MAX_LOSS_INTERVALS} given intervals and/or a seeded two-state Markov link; while the link is lost, "
    "dead reckoning from v and omega with its own drift (odometry_fallback = 1) or the last frame held "
    "and valid = 0. Samples its inputs at the start of each communication step; the outputs read after "
    "doStep(t_k, h) are the estimate held over the step."
)
_SEED_MAX = 2**31 - 1  # an FMI 2.0 Integer


def _loss_slots():
    slots = []
    for j in range(1, MAX_LOSS_INTERVALS + 1):
        start, end = _DEFAULTS.loss_intervals[j - 1] if j <= len(_DEFAULTS.loss_intervals) else (0.0, 0.0)
        slots += [
            parameter(f"loss{j}_start", start, "s", f"link loss {j} from this time (an empty interval: none)"),
            parameter(f"loss{j}_end", end, "s", f"link loss {j} until this time, >= loss{j}_start"),
        ]
    return tuple(slots)


_VARIABLES = (
    real_input("x", 0.0, "m", "true position x of the robot, from the plant"),
    real_input("y", 0.0, "m", "true position y of the robot, from the plant"),
    real_input("theta", 0.0, "rad", "true heading of the robot, from the plant"),
    real_input("v", 0.0, "m/s", "forward velocity, for the odometry"),
    real_input("omega", 0.0, "rad/s", "angular velocity, for the odometry"),
    real_output("x_m", "m", "estimated position x", "discrete"),
    real_output("y_m", "m", "estimated position y", "discrete"),
    real_output("theta_m", "rad", "estimated heading", "discrete"),
    real_output("valid", "1", "1 while the estimate follows the robot (camera or odometry), 0 while it holds",
                "discrete"),
    real_output("source", "1", "0 camera, 1 odometry, 2 the last frame held", "discrete"),
    parameter("h", _DEFAULTS.h, "s", "communication step, > 0; the step must be a whole multiple of it"),
    parameter("camera_period", _DEFAULTS.camera_period, "s", "time between frames, a whole multiple of h"),
    integer_parameter("latency", _DEFAULTS.latency, 0, MAX_LATENCY, "frames between taking a frame and its arrival"),
    parameter("quantization_position", _DEFAULTS.quantization_position, "m", "resolution of x, y; 0: none"),
    parameter("quantization_heading", _DEFAULTS.quantization_heading, "rad", "resolution of theta; 0: none"),
    parameter("sigma_position", _DEFAULTS.sigma_position, "m", "noise standard deviation of x and y, >= 0"),
    parameter("sigma_heading", _DEFAULTS.sigma_heading, "rad", "noise standard deviation of theta, >= 0"),
    integer_parameter("seed", _DEFAULTS.seed, 0, _SEED_MAX, "seed of the noise and of the random link"),
    parameter("loss_mean_up_time", _DEFAULTS.loss_mean_up_time, "s",
              "random link: mean time up, >= 0 (0: no random losses)"),
    parameter("loss_mean_down_time", _DEFAULTS.loss_mean_down_time, "s", "random link: mean time down, > 0 if used"),
    integer_parameter("odometry_fallback", _DEFAULTS.odometry_fallback, 0, 1,
                      "1: dead reckoning while the link is lost; 0: hold the last frame, valid = 0"),
    parameter("odometry_scale_error", _DEFAULTS.odometry_scale_error, "1", "odometry's speed error b_v, > -1"),
    parameter("odometry_heading_rate_bias", _DEFAULTS.odometry_heading_rate_bias, "rad/s",
              "odometry's turn-rate bias b_w"),
) + _loss_slots()

_STATE_KEYS = ("k", "estimate", "valid", "source", "link_up", "random_up", "last_rates", "frames")


class PositioningBlock(Block):
    """:class:`~wmr_cosim.core.positioning.CameraPositioning`: one step per h, inputs x, y, theta, v, omega."""

    # Before the first frame the estimate is the pose at the end of initialization.
    initial_dependencies = {"x_m": ("x",), "y_m": ("y",), "theta_m": ("theta",)}

    @staticmethod
    def core(values):
        """:class:`PositioningParameters` from parameter values (validates them)."""
        return PositioningParameters(
            h=values["h"], camera_period=values["camera_period"], latency=int(values["latency"]),
            quantization_position=values["quantization_position"], quantization_heading=values["quantization_heading"],
            sigma_position=values["sigma_position"], sigma_heading=values["sigma_heading"], seed=int(values["seed"]),
            loss_intervals=tuple((values[f"loss{j}_start"], values[f"loss{j}_end"])
                                 for j in range(1, MAX_LOSS_INTERVALS + 1)),
            loss_mean_up_time=values["loss_mean_up_time"], loss_mean_down_time=values["loss_mean_down_time"],
            odometry_fallback=int(values["odometry_fallback"]), odometry_scale_error=values["odometry_scale_error"],
            odometry_heading_rate_bias=values["odometry_heading_rate_bias"],
        )

    def __init__(self, values, start_time):
        params = self.core(values)
        self.camera = camera = CameraPositioning(params)
        camera.initialize(values["x"], values["y"], values["theta"], values["v"], values["omega"])
        self.sampling_period = params.h

    def outputs(self):
        c = self.camera
        return c.x, c.y, c.theta, float(c.valid), float(c.source)

    def sample(self, t, inputs):
        x, y, theta, valid, source = self.camera.step(t, *inputs)
        return x, y, theta, float(valid), float(source)

    def get_state(self):
        state = self.camera.get_state()
        return tuple(state[key] for key in _STATE_KEYS)  # numbers and lists only, in a fixed order

    def set_state(self, state):
        self.camera.set_state(dict(zip(_STATE_KEYS, state)))


def parameter_values(params):
    """The FMU's parameter values for :class:`PositioningParameters` ``params`` (at most the FMU's loss slots)."""
    if len(params.loss_intervals) > MAX_LOSS_INTERVALS:
        raise ValueError(f"{len(params.loss_intervals)} loss intervals: the FMU has {MAX_LOSS_INTERVALS} slots")
    values = {name: getattr(params, name) for name in (
        "h", "camera_period", "latency", "quantization_position", "quantization_heading", "sigma_position",
        "sigma_heading", "seed", "loss_mean_up_time", "loss_mean_down_time", "odometry_fallback",
        "odometry_scale_error", "odometry_heading_rate_bias")}
    for j in range(1, MAX_LOSS_INTERVALS + 1):
        start, end = params.loss_intervals[j - 1] if j <= len(params.loss_intervals) else (0.0, 0.0)
        values.update({f"loss{j}_start": start, f"loss{j}_end": end})
    return values


COMPONENT = Component("is_positioning", _DESCRIPTION, _VARIABLES, PositioningBlock, _STOP_TIME, sampled=True)
