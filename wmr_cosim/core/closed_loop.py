"""The control system of Fig. 3 simulated in one process, without FMUs.

This is the same sampled-data loop the co-simulation runs (docs/cosimulation.md), built
from the same core objects the FMUs wrap.  Each macro step k, at t_k = t_0 + k h:

* Gauss-Seidel (planner, controllers, then plant): the disturbance source gives
  d(t_k); the planner samples the plant's pose at t_k and gives v_r, theta_r; C-1
  and C-2 sample those and the plant's v, theta at t_k and give u1, u2; the plant
  integrates over [t_k, t_k+1] with u1, u2, d1, d2 held.  No delay is added.
* Jacobi: every block steps on the outputs of the previous macro step, so each
  discrete block downstream of another sees its value one step late.

Results follow the co-simulation's recording convention: row 0 holds the outputs
after initialization, row k+1 the outputs after macro step k (for a discrete block
that is the value it holds over [t_k, t_k+1]).  Signal names are
``<element>.<variable>`` as in ``results.csv``.
"""

from . import paper_case
from .disturbance import DisturbanceProfile
from .pifc import PIFCParameters, PIFuzzyController
from .plant import PlantParameters, PlantState, WheeledMobileRobot
from .planner import OuterLoop, PlannerParameters

__all__ = ["ClosedLoopSetup", "SIGNALS", "simulate_closed_loop", "paper_case_setup"]

SIGNALS = (
    "planner.x_r",
    "planner.y_r",
    "planner.v_r",
    "planner.theta_r",
    "planner.e_x",
    "planner.e_y",
    "pifc_v.u",
    "pifc_v.r_f",
    "pifc_v.e",
    "pifc_theta.u",
    "pifc_theta.r_f",
    "pifc_theta.e",
    "plant.x",
    "plant.y",
    "plant.theta",
    "plant.v",
    "plant.a_v",
    "plant.omega",
    "disturbance.d1",
    "disturbance.d2",
)


class ClosedLoopSetup:
    """Everything that defines one run of Fig. 3: the parameter objects of its five elements."""

    def __init__(self, plant, initial_state, planner, pifc_v, pifc_theta, d1, d2):
        self.plant = plant
        self.initial_state = PlantState(*initial_state)
        self.planner = planner
        self.pifc_v = pifc_v
        self.pifc_theta = pifc_theta
        self.d1 = d1
        self.d2 = d2


def paper_case_setup():
    """The paper case (section IV of the paper, with the choices of docs/cosimulation.md)."""
    planner = PlannerParameters()
    pifc = dict(beta=paper_case.BETA, T_sigma=paper_case.T_SIGMA, k_p=paper_case.K_P, h=paper_case.H,
                m=paper_case.M, n=paper_case.N, p=paper_case.P, ref_filter=paper_case.REF_FILTER)
    return ClosedLoopSetup(
        plant=PlantParameters(paper_case.K_P, paper_case.K_P, paper_case.T_SIGMA, paper_case.T_SIGMA),
        initial_state=PlantState(planner.x_start, planner.y_start, planner.initial_heading(), 0.0, 0.0, 0.0),
        planner=planner,
        pifc_v=PIFCParameters(B_e=paper_case.B_E1, **pifc),
        pifc_theta=PIFCParameters(B_e=paper_case.B_E2, **pifc),
        d1=DisturbanceProfile(paper_case.DELTA1),
        d2=DisturbanceProfile(paper_case.DELTA2),
    )


def simulate_closed_loop(setup, stop_time, step, start_time=0.0, algorithm="gauss-seidel"):
    """Simulate Fig. 3 from ``start_time`` to ``stop_time`` with macro step ``step``.

    Returns ``(times, signals)``: a list of communication points and a dict
    ``name -> list`` with one value per point (names in :data:`SIGNALS`).
    Raises :class:`~.errors.TrackingError` if the outer loop diverges.
    """
    if algorithm not in ("gauss-seidel", "jacobi"):
        raise ValueError(f"unknown algorithm {algorithm!r}")
    n_steps = int(round((stop_time - start_time) / step))
    robot = WheeledMobileRobot(setup.plant, setup.initial_state)
    planner = OuterLoop(setup.planner)
    c1 = PIFuzzyController(setup.pifc_v)
    c2 = PIFuzzyController(setup.pifc_theta)
    s = robot.state
    planner.initialize(s.x, s.y, s.theta)
    d = (setup.d1(start_time), setup.d2(start_time))

    times = []
    rows = []

    def record(t):
        s = robot.state
        times.append(t)
        rows.append((planner.x_r, planner.y_r, planner.v_r, planner.theta_r, planner.e_x, planner.e_y,
                     c1.u, c1.r_f, c1.e, c2.u, c2.r_f, c2.e,
                     s.x, s.y, s.theta, s.v, s.a_v, s.omega, d[0], d[1]))

    record(start_time)
    jacobi = algorithm == "jacobi"
    for k in range(n_steps):
        t = start_time + k * step
        s = robot.state
        if jacobi:
            v_r, theta_r, u1, u2, d_held = planner.v_r, planner.theta_r, c1.u, c2.u, d
        d = (setup.d1(t), setup.d2(t))
        planner.step(t, s.x, s.y, s.theta)
        if not jacobi:
            v_r, theta_r = planner.v_r, planner.theta_r
        c1.step(v_r, s.v)
        c2.step(theta_r, s.theta)
        if not jacobi:
            u1, u2, d_held = c1.u, c2.u, d
        robot.advance(u1, u2, d_held[0], d_held[1], step)
        record(start_time + (k + 1) * step)
    columns = list(zip(*rows))
    return times, {name: list(col) for name, col in zip(SIGNALS, columns)}
