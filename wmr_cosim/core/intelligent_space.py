"""The paper case in its Intelligent Space: camera positioning, two people, on-line planning.

The scenario (docs/intelligent_space.md): the paper case of section IV unchanged, with

* camera positioning between the plant and the planner (:data:`POSITIONING`): frames every
  0.2 s, one frame of latency, 1 cm and 0.01 rad resolution, noise 1 cm and 0.01 rad, odometry
  fallback with 2 % scale error and 0.001 rad/s heading drift;
* two people (:data:`PEOPLE`) whose paths cross the paper's reference path where the reference
  passes at t = 250 s and t = 650 s: each walks in at 1 m/s, stands 0.3 m to the inner side of
  the path while the robot comes by, and walks on across;
* the planner on-line (:data:`ONLINE`, :mod:`.online_planner`); with ``online = 0`` it is the
  paper's off-line planner, fed the measured pose as well.

:func:`simulate_intelligent_space` runs it in one process, as :mod:`.closed_loop` runs Fig. 3:
each macro step k at t_k, Gauss-Seidel, positioning (plant pose at t_k) -> planner (people at
t_k) -> C-1, C-2 -> plant and pedestrians over [t_k, t_k+1].  Rows follow the co-simulation's recording
convention (row 0 after initialization, row k+1 after step k: for the sampled blocks the value
held over [t_k, t_k+1]).  The people are a continuous source, like the plant: row k holds their
positions at t_k, which the planner reads in step k.  The clearance is computed from the recorded
true positions of the robot and the people, so ``results.csv`` gives the same.

:func:`sensing_degradation` measures the rms tracking error (reference to true position) against
camera latency, noise and a link loss with and without the odometry fallback.
"""

import math
from collections import namedtuple
from dataclasses import dataclass, field, replace

from .clearance import Target, clearance_series, min_clearance, obstacle_targets
from .closed_loop import SIGNALS as CLOSED_LOOP_SIGNALS, paper_case_setup
from .errors import ParameterError, TrackingError
from .online_planner import PERSON_CIRCLE, OnlineOuterLoop, OnlineParameters
from .pedestrians import Pedestrians, PersonPath
from .pifc import PIFuzzyController
from .planner import OuterLoop
from .plant import WheeledMobileRobot
from .positioning import CameraPositioning, PositioningParameters
from . import paper_case

__all__ = [
    "POSITIONING",
    "PEOPLE",
    "ONLINE",
    "STOP_TIME",
    "GOAL_TOLERANCE",
    "REQUIRED_CLEARANCE",
    "IntelligentSpaceSetup",
    "intelligent_space_setup",
    "signal_names",
    "simulate_intelligent_space",
    "IntelligentSpaceRun",
    "tracking_errors",
    "rms_tracking_error",
    "estimate_errors",
    "DegradationPoint",
    "degradation_point",
    "sensing_degradation",
]

STOP_TIME = paper_case.STOP_TIME
GOAL_TOLERANCE = 0.1  # m: the robot has reached the goal (issue 12)
REQUIRED_CLEARANCE = 0.5  # m: the least distance to keep from an obstacle or a person (issue 12)

# Cameras of the space (assumed values in the range of the IS literature, docs/intelligent_space.md).
POSITIONING = PositioningParameters(
    h=paper_case.H,
    camera_period=0.2,
    latency=1,
    quantization_position=0.01,
    quantization_heading=0.01,
    sigma_position=0.01,
    sigma_heading=0.01,
    seed=12,
    odometry_fallback=1,
    odometry_scale_error=0.02,
    odometry_heading_rate_bias=0.001,
)

# Two people across the reference path (10) of the paper case.  Person 1: the reference passes
# (11.79, 5.29) at t = 250 s heading (-0.15, 0.99); person 1 walks in from the outer side, stands
# at 0.3 m to the inner side from t = 143.3 s to 333.3 s and walks on.  Person 2 likewise at
# (7.04, 11.31), passed at t = 650 s heading (-0.92, 0.38); it stands from 543.3 s to 763.3 s.
PEOPLE = (
    PersonPath(waypoints=((14.8, 5.7), (11.5, 5.25), (7.8, 4.7)), speeds=1.0, start_time=140.0,
               pauses=(0.0, 190.0), name="person 1"),
    PersonPath(waypoints=((8.2, 14.1), (6.95, 11.05), (5.7, 8.1)), speeds=1.0, start_time=540.0,
               pauses=(0.0, 220.0), name="person 2"),
)

ONLINE = OnlineParameters(person_model=PERSON_CIRCLE, person_radius=1.0, horizon=2.0, prediction_points=1)


@dataclass
class IntelligentSpaceSetup:
    """One run of the scenario: the paper case's setup and the space's parts."""

    closed_loop: object = field(default_factory=paper_case_setup)
    positioning: PositioningParameters = POSITIONING
    people: tuple = PEOPLE
    online: OnlineParameters = ONLINE
    online_mode: int = 1  # 1: on-line planner; 0: the paper's off-line planner

    def __post_init__(self):
        if self.online_mode not in (0, 1):
            raise ParameterError(f"online = {self.online_mode!r} is not allowed: it must be 0 (off-line) or 1 (on-line)")
        if abs(self.positioning.h - self.closed_loop.planner.h) > 1e-12:
            raise ParameterError(
                f"positioning h = {self.positioning.h:g} s is not allowed: it must be the planner's "
                f"sampling period h = {self.closed_loop.planner.h:g} s"
            )


def intelligent_space_setup(online_mode=1, **changes):
    """The scenario, with the planner on-line (1) or off-line (0); ``changes`` replace setup fields."""
    return replace(IntelligentSpaceSetup(online_mode=online_mode), **changes)


def signal_names(n_people):
    """Recorded signals: Fig. 3's, the positioning's and the people's ``<element>.<variable>``."""
    names = list(CLOSED_LOOP_SIGNALS)
    names += ["is_positioning.x_m", "is_positioning.y_m", "is_positioning.theta_m",
              "is_positioning.valid", "is_positioning.source"]
    for i in range(1, n_people + 1):
        names += [f"pedestrians.p{i}_x", f"pedestrians.p{i}_y", f"pedestrians.p{i}_vx", f"pedestrians.p{i}_vy"]
    return tuple(names)


@dataclass
class IntelligentSpaceRun:
    """What :func:`simulate_intelligent_space` returns."""

    times: list
    signals: dict
    clearance: object  # Clearance(distance, what, time)
    clearance_distance: list  # per recorded sample
    clearance_what: list
    goal: tuple  # (x, y), m
    diverged: object = None  # (t, message) if the outer loop diverged (stop_on_divergence)

    @property
    def final_distance(self):
        """Distance of the robot from the goal at the end (m)."""
        s = self.signals
        return math.hypot(s["plant.x"][-1] - self.goal[0], s["plant.y"][-1] - self.goal[1])


def simulate_intelligent_space(setup, stop_time=STOP_TIME, step=None, start_time=0.0, stop_on_divergence=False):
    """Run the scenario in one process; returns an :class:`IntelligentSpaceRun`.

    ``step`` is the macro step (default: the planner's h, the only one the positioning takes).
    Raises :class:`~.errors.TrackingError` if the outer loop diverges, or with
    ``stop_on_divergence`` returns the run up to there, its ``diverged`` saying when and why.
    """
    cl = setup.closed_loop
    h = cl.planner.h
    step = h if step is None else step
    if abs(step - h) > 1e-12:
        raise ParameterError(f"step = {step:g} s is not allowed here: the in-process run steps at h = {h:g} s")
    n_steps = int(round((stop_time - start_time) / step))
    robot = WheeledMobileRobot(cl.plant, cl.initial_state)
    planner = OnlineOuterLoop(cl.planner, setup.online) if setup.online_mode else OuterLoop(cl.planner)
    if not setup.online_mode:
        planner.precompute()
    c1 = PIFuzzyController(cl.pifc_v)
    c2 = PIFuzzyController(cl.pifc_theta)
    camera = CameraPositioning(setup.positioning)
    walkers = Pedestrians(setup.people)
    s = robot.state
    camera.initialize(s.x, s.y, s.theta, s.v, s.omega)
    planner.initialize(camera.x, camera.y, camera.theta)
    d = (cl.d1(start_time), cl.d2(start_time))

    times = []
    rows = []

    def record(t):
        s = robot.state
        row = [planner.x_r, planner.y_r, planner.v_r, planner.theta_r, planner.e_x, planner.e_y,
               c1.u, c1.r_f, c1.e, c2.u, c2.r_f, c2.e,
               s.x, s.y, s.theta, s.v, s.a_v, s.omega, d[0], d[1],
               camera.x, camera.y, camera.theta, camera.valid, camera.source]
        for person in walkers.states(t):  # a continuous source: its outputs at the communication point
            row.extend(person)
        times.append(t)
        rows.append(row)

    record(start_time)
    online = setup.online_mode
    diverged = None
    for k in range(n_steps):
        t = start_time + k * step
        s = robot.state
        d = (cl.d1(t), cl.d2(t))
        people = walkers.states(t)
        xm, ym, thm, _, _ = camera.step(t, s.x, s.y, s.theta, s.v, s.omega)
        try:
            if online:
                planner.step(t, xm, ym, thm, people)
            else:
                planner.step(t, xm, ym, thm)
        except TrackingError as e:
            if not stop_on_divergence:
                raise
            diverged = (t, str(e))
            break
        c1.step(planner.v_r, s.v)
        c2.step(planner.theta_r, s.theta)
        robot.advance(c1.u, c2.u, d[0], d[1], step)
        record(start_time + (k + 1) * step)

    names = signal_names(len(walkers))
    signals = {name: list(col) for name, col in zip(names, zip(*rows))}
    targets = obstacle_targets(cl.planner.obstacles)
    for i, person in enumerate(walkers.people, start=1):
        targets.append(Target(person.name, signals[f"pedestrians.p{i}_x"], signals[f"pedestrians.p{i}_y"]))
    rx, ry = signals["plant.x"], signals["plant.y"]
    distances, whats = clearance_series(times, rx, ry, targets)
    return IntelligentSpaceRun(times, signals, min_clearance(times, rx, ry, targets), distances, whats,
                               (cl.planner.x_goal, cl.planner.y_goal), diverged)


def tracking_errors(run):
    """Distance from the reference to the robot's true position at every recorded sample (m)."""
    s = run.signals
    return [math.hypot(xr - x, yr - y) for xr, yr, x, y in zip(s["planner.x_r"], s["planner.y_r"], s["plant.x"], s["plant.y"])]


def rms_tracking_error(run):
    """Root mean square over the run of the distance from the reference to the robot's true position (m)."""
    errors = tracking_errors(run)
    return math.sqrt(sum(e * e for e in errors) / len(errors))


def estimate_errors(run):
    """Distance from the positioning's estimate to the true position it was made from, per step (m).

    Row k+1 holds the estimate made at t_k (held over [t_k, t_k+1]); row k the true pose at t_k.
    """
    s = run.signals
    xm, ym = s["is_positioning.x_m"], s["is_positioning.y_m"]
    x, y = s["plant.x"], s["plant.y"]
    return [math.hypot(xm[k + 1] - x[k], ym[k + 1] - y[k]) for k in range(len(x) - 1)]


DegradationPoint = namedtuple("DegradationPoint", "rms_tracking_error max_tracking_error max_estimate_error diverged_at")
DegradationPoint.__doc__ = (
    "One run of :func:`sensing_degradation`: the rms and largest distance reference - true position (m), "
    "the largest estimate error (m), and when the outer loop diverged (s, None if it did not)."
)


def degradation_point(positioning, stop_time):
    """The paper case (off-line planner, no people) with ``positioning``, run to ``stop_time``."""
    setup = intelligent_space_setup(online_mode=0, positioning=positioning, people=())
    run = simulate_intelligent_space(setup, stop_time, stop_on_divergence=True)
    errors = tracking_errors(run)
    return DegradationPoint(
        math.sqrt(sum(e * e for e in errors) / len(errors)),
        max(errors),
        max(estimate_errors(run)),
        run.diverged[0] if run.diverged else None,
    )


def sensing_degradation(latencies=(0, 20, 60, 80), sigmas=(0.0, 0.02, 0.05, 0.08), loss_start=100.0,
                        loss_durations=(5.0, 10.0, 30.0), stop_time=300.0):
    """Tracking and estimate errors against the positioning's latency, noise and link losses.

    Each run is the paper case with the off-line planner and no people (their detours are not
    tracking errors), from 0 to ``stop_time``, fed by a camera that takes a frame every h, is
    exact and is never lost, but for the one thing varied:

    * ``latency``: L camera samples of latency, for L in ``latencies``;
    * ``sigma``: noise sigma on x and y (m) and on the heading (the same number in rad);
    * ``loss_odometry`` / ``loss_hold``: the link lost over [loss_start, loss_start + D) for D in
      ``loss_durations``, with the odometry fallback (the drift of :data:`POSITIONING`) or without.

    Returns ``{"latency": {L: point}, "sigma": {s: point}, "loss_odometry": {D: point},
    "loss_hold": {D: point}}`` of :class:`DegradationPoint`.
    """
    ideal = PositioningParameters(h=paper_case.H, camera_period=paper_case.H, seed=POSITIONING.seed,
                                  odometry_scale_error=POSITIONING.odometry_scale_error,
                                  odometry_heading_rate_bias=POSITIONING.odometry_heading_rate_bias)

    def lost(duration, fallback):
        return replace(ideal, loss_intervals=((loss_start, loss_start + duration),), odometry_fallback=fallback)

    return {
        "latency": {L: degradation_point(replace(ideal, latency=L), stop_time) for L in latencies},
        "sigma": {s: degradation_point(replace(ideal, sigma_position=s, sigma_heading=s), stop_time) for s in sigmas},
        "loss_odometry": {D: degradation_point(lost(D, 1), stop_time) for D in loss_durations},
        "loss_hold": {D: degradation_point(lost(D, 0), stop_time) for D in loss_durations},
    }
