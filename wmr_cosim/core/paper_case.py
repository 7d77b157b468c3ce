"""The paper's case study (section IV), as data.

Values the paper gives are marked (paper); the ones it leaves open are the
project's choices (docs/cosimulation.md) and can be changed like any parameter.

Standard library only: the FMUs take their default parameter values from here.
"""

import math

from .potential_field import Source, field

__all__ = [
    "OBSTACLES",
    "GOAL",
    "START",
    "K_P",
    "T_SIGMA",
    "BETA",
    "H",
    "B_E1",
    "B_E2",
    "M",
    "N",
    "P",
    "REF_FILTER",
    "STOP_TIME",
    "DELTA1",
    "DELTA2",
    "SWITCHING_TIMES",
    "STEP_WEIGHTS",
    "SPEED",
    "EPS",
    "MAX_TRACKING_ERROR",
    "initial_heading",
    "sources",
]

OBSTACLES = (Source(7.0, 2.0, 0.2), Source(5.0, 7.0, 0.2), Source(1.0, 2.0, 0.1))  # (paper)
GOAL = Source(1.0, 11.0, -1.0)  # (paper)
START = (10.0, 1.0)  # (paper)

K_P = 1.0  # k_p1 = k_p2 (paper)
T_SIGMA = 1.0  # T_sigma1 = T_sigma2, s (paper)
BETA = 4.0  # beta1 = beta2 (paper)
H = 0.1  # sampling period, s (paper)
B_E1 = 0.3  # velocity controller C-1 (paper)
B_E2 = 0.45  # angle controller C-2 (paper)
M, N, P = 0.8, 1.2, 1.4  # output singleton positions (paper)
REF_FILTER = 1  # reference filters (15) (paper)
STOP_TIME = 1200.0  # s (paper)

# Disturbances (20): d_i = delta_i * sum_j w_j sigma(t - t_j)  (paper)
DELTA1 = 0.006
DELTA2 = 0.09
SWITCHING_TIMES = (110.0, 220.0, 440.0, 550.0, 770.0, 880.0)
STEP_WEIGHTS = (1.0, -1.0, -1.0, 1.0, 1.0, -1.0)

# Not given by the paper (docs/cosimulation.md).
SPEED = 0.02  # reference speed V, m/s
EPS = 0.2  # eps_x = eps_y, m
MAX_TRACKING_ERROR = 5.0  # divergence bound of the outer loop, m (docs/cosimulation.md)


def sources(obstacles=OBSTACLES, goal=GOAL):
    """All singular points of the field: obstacles then the goal."""
    return tuple(obstacles) + (goal,)


def initial_heading(start=START, obstacles=OBSTACLES, goal=GOAL):
    """Heading along the field at the start point (the robot starts aligned, docs/cosimulation.md)."""
    rx, ry = field(sources(obstacles, goal), start[0], start[1])
    return math.atan2(ry, rx)
