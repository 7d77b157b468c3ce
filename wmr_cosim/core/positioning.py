"""Camera positioning of the Intelligent Space, with on-board odometry when the link is lost.

The space's cameras see the robot at camera samples t_j = t_0 + j T_cam, T_cam = N h a whole
multiple of the communication step h.  A frame reaches the robot L camera samples after it was
taken (processing and transmission latency), quantized to the camera's resolution q and with
Gaussian noise (docs/intelligent_space.md, SPEC section 8)::

    z_j = Q_q(p(t_{j-L})) + n_{j-L},   Q_q(s) = q floor(s/q + 1/2),   n ~ N(0, diag(s_p, s_p, s_th)^2)

and is held until the next frame.  Before t_0 the robot stands at its initial pose, so the
first L frames show it there.

The link from the space to the robot can be lost, over given intervals [t_a, t_b) and/or by a
seeded two-state Markov process (mean up and down times T_up, T_down; sampled at h, a state
lasts ceil(Exp(T)/h) steps).  While it is lost, no frame arrives and, if the fallback is on,
on-board odometry integrates (dead reckoning) from the last estimate::

    x' = v^ cos th^,  y' = v^ sin th^,  th^' = w^,   v^ = (1 + b_v) v,  w^ = w + b_w

with v, w the robot's speed and turn rate averaged over the step (exact arc for constant
rates).  The estimate is the camera's again with the first frame after the link returns.
Without the fallback the estimate holds the last frame and is flagged invalid.

Outputs per step: the estimate (x, y, theta), ``valid`` (1 while the estimate follows the robot:
camera or odometry, 0 while it only holds) and ``source`` (:data:`SOURCE_CAMERA`,
:data:`SOURCE_ODOMETRY`, :data:`SOURCE_HOLD`).  The heading is kept continuous (the space's
tracker unwraps it), as the planner expects of the plant's theta.

Noise and random losses are counter-based: draw n of a stream is SplitMix64's output n
(Steele, Lea, Flood 2014; the generator of Java's SplittableRandom), so a run with the same
seed is the same whatever the stepping, and the state holds no generator.

Standard library only: this module travels inside the positioning FMU.
"""

import math
from dataclasses import dataclass

from .disturbance import unit_step  # the switching times' tolerance, shared with (20)
from .errors import ParameterError, require_finite, require_integer_range, require_positive
from . import paper_case

__all__ = [
    "SOURCE_CAMERA",
    "SOURCE_ODOMETRY",
    "SOURCE_HOLD",
    "MAX_LOSS_INTERVALS",
    "MAX_LATENCY",
    "PositioningParameters",
    "CameraPositioning",
    "quantize",
    "dead_reckoning_arc",
    "splitmix64",
    "uniform",
    "gaussian",
]

SOURCE_CAMERA = 0  # the estimate is the last camera frame
SOURCE_ODOMETRY = 1  # the link is lost (or no frame since it returned): dead reckoning
SOURCE_HOLD = 2  # the link is lost and there is no fallback: the last frame held, valid = 0

MAX_LOSS_INTERVALS = 4  # given loss intervals an FMU declares (the core takes any number)
MAX_LATENCY = 1000  # camera samples

STREAM_NOISE = 1  # random streams of one seed
STREAM_LINK = 2

_MASK = (1 << 64) - 1
_GAMMA = 0x9E3779B97F4A7C15
_TWO_PI = 2.0 * math.pi


def splitmix64(seed, n):
    """Output n (n = 1, 2, ...) of SplitMix64 seeded with ``seed``: one 64-bit integer."""
    z = (seed + n * _GAMMA) & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def uniform(seed, stream, index):
    """Draw ``index`` (>= 0) of ``stream`` for ``seed``: a double in the open interval (0, 1)."""
    key = splitmix64(seed & _MASK, stream)
    return ((splitmix64(key, index + 1) >> 11) + 0.5) * 2.0 ** -53


def gaussian(seed, stream, index):
    """Draw ``index`` of a standard normal stream (Box-Muller on two uniforms)."""
    u1 = uniform(seed, stream, 2 * index)
    u2 = uniform(seed, stream, 2 * index + 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)


def quantize(value, step):
    """Mid-tread quantizer ``step floor(value/step + 1/2)``; ``step = 0`` leaves the value."""
    if step == 0.0:
        return float(value)
    return step * math.floor(value / step + 0.5)


def dead_reckoning_arc(x, y, theta, v, omega, dt):
    """Pose after ``dt`` at constant speed v and turn rate omega: the exact arc of x' = v cos th, ...

    Written with the chord, ``v dt sinc(omega dt/2)`` along ``theta + omega dt/2``, which is
    exact and stays accurate as omega goes to 0 (a straight line).
    """
    half = 0.5 * omega * dt
    chord = v * dt * (math.sin(half) / half if abs(half) > 1e-8 else 1.0 - half * half / 6.0)
    mid = theta + half
    return x + chord * math.cos(mid), y + chord * math.sin(mid), theta + 2.0 * half


@dataclass(frozen=True)
class PositioningParameters:
    """The space's camera positioning and the robot's odometry (docs/intelligent_space.md).

    Defaults: an ideal camera (a frame every step, no latency, exact, no noise, never lost):
    the estimate is then the true pose.

    Attributes
    ----------
    h : float
        Communication step (s): the component steps once per h.
    camera_period : float
        T_cam (s), a whole multiple of h.
    latency : int
        L, camera samples between taking a frame and its arrival.
    quantization_position, quantization_heading : float
        Q steps (m, rad); 0: not quantized.
    sigma_position, sigma_heading : float
        Noise standard deviations (m on x and y each, rad); 0: no noise.
    seed : int
        Seed of the noise and of the random link losses (0 .. 2**64 - 1).
    loss_intervals : tuple of (t_start, t_end)
        Times (s) the link is lost, each [t_start, t_end); an empty one (t_end = t_start) is dropped.
    loss_mean_up_time, loss_mean_down_time : float
        Mean up and down times (s) of the random link; ``loss_mean_up_time = 0``: no random losses.
    odometry_fallback : int
        1: dead reckoning while the link is lost; 0: hold the last frame (valid = 0).
    odometry_scale_error, odometry_heading_rate_bias : float
        b_v (v^ = (1 + b_v) v, > -1) and b_w (rad/s, w^ = w + b_w).
    """

    h: float = paper_case.H
    camera_period: float = paper_case.H
    latency: int = 0
    quantization_position: float = 0.0
    quantization_heading: float = 0.0
    sigma_position: float = 0.0
    sigma_heading: float = 0.0
    seed: int = 1
    loss_intervals: tuple = ()
    loss_mean_up_time: float = 0.0
    loss_mean_down_time: float = 0.0
    odometry_fallback: int = 1
    odometry_scale_error: float = 0.0
    odometry_heading_rate_bias: float = 0.0

    def __post_init__(self):
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        h = require_positive("h", self.h)
        put("h", h)
        period = require_positive("camera_period", self.camera_period)
        ratio = period / h
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
            raise ParameterError(
                f"camera_period = {period:g} s is not allowed: it must be a whole multiple of the "
                f"communication step h = {h:g} s (N h with N = 1, 2, ...)"
            )
        put("camera_period", period)
        put("latency", require_integer_range("latency", self.latency, 0, MAX_LATENCY))
        for name in ("quantization_position", "quantization_heading", "sigma_position", "sigma_heading",
                     "loss_mean_up_time", "loss_mean_down_time"):
            value = require_finite(name, getattr(self, name))
            if value < 0.0:
                raise ParameterError(f"{name} = {value:g} is not allowed: it must be >= 0")
            put(name, value)
        if self.loss_mean_up_time > 0.0 and not self.loss_mean_down_time > 0.0:
            raise ParameterError(
                f"loss_mean_down_time = {self.loss_mean_down_time:g} s is not allowed with random losses "
                f"(loss_mean_up_time = {self.loss_mean_up_time:g} s): it must be > 0"
            )
        put("seed", require_integer_range("seed", self.seed, 0, _MASK))
        intervals = []
        for j, interval in enumerate(self.loss_intervals, start=1):
            try:
                start, end = interval
            except (TypeError, ValueError):
                raise ParameterError(f"loss interval {j} = {interval!r} is not allowed: it must be (t_start, t_end)")
            start = require_finite(f"loss{j}_start", start)
            end = require_finite(f"loss{j}_end", end)
            if end < start:
                raise ParameterError(
                    f"loss{j}_end = {end:g} s is not allowed: it must be >= loss{j}_start = {start:g} s"
                )
            if end > start:  # [t, t) is empty: an FMU's unused interval (0, 0)
                intervals.append((start, end))
        put("loss_intervals", tuple(intervals))
        put("odometry_fallback", require_integer_range("odometry_fallback", self.odometry_fallback, 0, 1))
        scale = require_finite("odometry_scale_error", self.odometry_scale_error)
        if not scale > -1.0:
            raise ParameterError(
                f"odometry_scale_error = {scale:g} is not allowed: it must be > -1 (v^ = (1 + b_v) v keeps the sign of v)"
            )
        put("odometry_scale_error", scale)
        put("odometry_heading_rate_bias", require_finite("odometry_heading_rate_bias", self.odometry_heading_rate_bias))

    @property
    def samples_per_frame(self):
        """N = T_cam / h."""
        return round(self.camera_period / self.h)

    def link_lost_in_intervals(self, t):
        """Whether t lies in one of the given loss intervals (ends reached as the disturbance's steps are)."""
        return any(unit_step(t, a) and not unit_step(t, b) for a, b in self.loss_intervals)


class CameraPositioning:
    """The estimate of the robot's pose the planner receives; :meth:`step` once per communication step.

    Parameters
    ----------
    params : PositioningParameters

    Attributes
    ----------
    x, y, theta : float
        The estimate of the last step (before the first: from :meth:`initialize`).
    valid, source : int
        See the module docstring.
    link_up : int
        1 if the link was up at the last step.
    """

    def __init__(self, params):
        self.params = params
        self._n = params.samples_per_frame
        self._p_up_down = -math.expm1(-params.h / params.loss_mean_up_time) if params.loss_mean_up_time > 0 else 0.0
        self._p_down_up = -math.expm1(-params.h / params.loss_mean_down_time) if params.loss_mean_up_time > 0 else 0.0
        self._k = 0
        self._frames = []  # poses taken at the last L + 1 camera samples, oldest first
        self._random_up = True
        self._v = 0.0
        self._omega = 0.0
        self.x = self.y = self.theta = 0.0
        self.valid = 1
        self.source = SOURCE_CAMERA
        self.link_up = 1

    # -- the camera ------------------------------------------------------------------------

    def frame(self, j, x, y, theta):
        """The frame z_j taken at camera sample j of the pose (x, y, theta): quantized, with noise."""
        p = self.params
        zx = quantize(x, p.quantization_position)
        zy = quantize(y, p.quantization_position)
        zt = quantize(theta, p.quantization_heading)
        if p.sigma_position > 0.0:
            zx += p.sigma_position * gaussian(p.seed, STREAM_NOISE, 3 * j)
            zy += p.sigma_position * gaussian(p.seed, STREAM_NOISE, 3 * j + 1)
        if p.sigma_heading > 0.0:
            zt += p.sigma_heading * gaussian(p.seed, STREAM_NOISE, 3 * j + 2)
        return zx, zy, zt

    def initialize(self, x, y, theta, v=0.0, omega=0.0):
        """Outputs before the first step: the frame of the initial pose (the robot stood there before t_0)."""
        latency = self.params.latency
        self._frames = [self.frame(j, x, y, theta) for j in range(-latency, 0)]
        frame = self._frames[0] if latency else self.frame(0, x, y, theta)  # what step 0 delivers
        self._v = float(v)
        self._omega = float(omega)
        self.x, self.y, self.theta = frame
        self.valid = 1
        self.source = SOURCE_CAMERA
        self.link_up = 1

    # -- the link --------------------------------------------------------------------------

    def _random_link(self, k):
        """The Markov link at step k (up at k = 0); advances its state."""
        if self._p_up_down == 0.0:
            return True
        if k > 0:
            u = uniform(self.params.seed, STREAM_LINK, k)
            if self._random_up:
                self._random_up = not u < self._p_up_down
            else:
                self._random_up = u < self._p_down_up
        return self._random_up

    # -- one step --------------------------------------------------------------------------

    def step(self, t, x, y, theta, v, omega):
        """One communication step at time t from the robot's true pose and its v, omega.

        Returns ``(x, y, theta, valid, source)``, the estimate held over [t, t + h].
        """
        p = self.params
        k = self._k
        self._k = k + 1
        up = self._random_link(k) and not p.link_lost_in_intervals(t)
        camera_sample = k % self._n == 0
        if camera_sample:
            j = k // self._n
            self._frames.append(self.frame(j, x, y, theta))
            arrived = self._frames.pop(0)  # z_j = frame taken at sample j - L
        if up and camera_sample:
            self.x, self.y, self.theta = arrived
            self.valid = 1
            self.source = SOURCE_CAMERA
        elif not up or self.source != SOURCE_CAMERA:
            if p.odometry_fallback:
                if k > 0:  # odometry moves the estimate over [t - h, t]
                    v_hat = (1.0 + p.odometry_scale_error) * 0.5 * (self._v + v)
                    w_hat = 0.5 * (self._omega + omega) + p.odometry_heading_rate_bias
                    self.x, self.y, self.theta = dead_reckoning_arc(self.x, self.y, self.theta, v_hat, w_hat, p.h)
                self.valid = 1
                self.source = SOURCE_ODOMETRY
            else:
                self.valid = 0
                self.source = SOURCE_HOLD
        self._v = float(v)
        self._omega = float(omega)
        self.link_up = int(up)
        return self.x, self.y, self.theta, self.valid, self.source

    # -- state -----------------------------------------------------------------------------

    def get_state(self):
        """What the next step depends on beyond the parameters, as plain (JSON-able) data."""
        return {
            "k": self._k,
            "estimate": [self.x, self.y, self.theta],
            "valid": self.valid,
            "source": self.source,
            "link_up": self.link_up,
            "random_up": int(self._random_up),
            "last_rates": [self._v, self._omega],
            "frames": [list(f) for f in self._frames],
        }

    def set_state(self, state):
        """Restore what :meth:`get_state` returned (also after a JSON round trip)."""
        k = state["k"]
        if not (isinstance(k, int) and k >= 0):
            raise ValueError(f"step index k = {k!r} is not allowed: it must be a whole number >= 0")
        frames = [tuple(float(v) for v in f) for f in state["frames"]]
        if len(frames) != self.params.latency or any(len(f) != 3 for f in frames):
            raise ValueError(f"the positioning state holds {len(frames)} frames of (x, y, theta), "
                             f"its latency needs {self.params.latency}")
        source = int(state["source"])
        if source not in (SOURCE_CAMERA, SOURCE_ODOMETRY, SOURCE_HOLD):
            raise ValueError(f"source = {source!r} is not allowed: it must be 0, 1 or 2")
        self._k = k
        self.x, self.y, self.theta = (float(v) for v in state["estimate"])
        self.valid = int(state["valid"])
        self.source = source
        self.link_up = int(state["link_up"])
        self._random_up = bool(state["random_up"])
        self._v, self._omega = (float(v) for v in state["last_rates"])
        self._frames = frames
