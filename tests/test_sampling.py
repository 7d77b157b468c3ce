"""Sampled components given a communication step of N h (docs/cosimulation.md, SPEC section 7).

A step of N h takes N samples with the inputs held over the whole step; the outputs after it
are those of the last sample.  The reference each time is the same FMU stepped N times with h
and the inputs held, by the host.  Any other step is refused and changes nothing.
"""

import math
import re

import pytest
from fmpy.fmi1 import FMICallException

from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.fmi2 import StepRefused, slave_class
from wmr_cosim.components.interface import samples_in_step
from wmr_cosim.components.registry import COMPONENTS

from conftest import get, set_

H = 0.1
PIFC_OUT = ("u", "r_f", "e")
PLANNER_OUT = ("x_r", "y_r", "v_r", "theta_r", "e_x", "e_y")

# Held inputs per long step, and N: inputs that make the fuzzy block and the filter work.
PIFC_BLOCKS = [(10, 0.02, 0.0), (10, 0.02, 0.004), (3, 0.05, 0.01), (1, 0.05, 0.02), (16, -0.01, 0.03),
               (10, 0.0, -0.02)]
# A robot lagging behind the start, then moving: both branches of (3), (4) are taken.
PLANNER_BLOCKS = [(10, 10.0, 1.0, 0.4), (10, 9.95, 1.01, 0.5), (5, 9.7, 1.1, 0.6), (1, 9.9, 1.05, 0.6),
                  (16, 9.85, 1.08, 0.7), (10, 9.8, 1.1, 0.8)]


def test_pifc_step_of_n_h_equals_n_steps_of_h_with_inputs_held(fmu_dir, host):
    fmu = fmu_path(fmu_dir, "pifc")
    long, short = (host.instantiate(fmu, name, real={"B_e": 0.45}, integer={"ref_filter": 2})
                   for name in ("long", "short"))
    t = 0.0
    for n, r, y in PIFC_BLOCKS:
        for s in (long, short):
            set_(s, r=r, y=y)
        long.doStep(t, n * H)
        for k in range(n):
            short.doStep(t + k * H, H)
        t += n * H
        assert get(long, *PIFC_OUT) == get(short, *PIFC_OUT), (n, r, y)  # bit-identical
    assert get(long, "u")[0] != 0.0


def test_planner_step_of_n_h_equals_n_steps_of_h_with_inputs_held(fmu_dir, host):
    fmu = fmu_path(fmu_dir, "planner")
    long, short = host.instantiate(fmu, "long"), host.instantiate(fmu, "short")
    t = 0.0
    corrections = 0
    for n, x, y, theta in PLANNER_BLOCKS:
        for s in (long, short):
            set_(s, x=x, y=y, theta=theta)
        long.doStep(t, n * H)
        for k in range(n):
            short.doStep(t + k * H, H)
        t += n * H
        assert get(long, *PLANNER_OUT) == get(short, *PLANNER_OUT), (n, x, y)
        e_x, e_y = get(long, "e_x", "e_y")
        corrections += max(abs(e_x), abs(e_y)) > 0.2  # eps: the correction branch e/h
    assert 0 < corrections < len(PLANNER_BLOCKS)


def test_a_step_of_3_h_summed_by_the_host_is_three_samples(fmu_dir, host):
    """0.1 + 0.1 + 0.1 = 0.30000000000000004: within the relative tolerance of 3 h."""
    fmu = fmu_path(fmu_dir, "pifc")
    long, short = host.instantiate(fmu, "long"), host.instantiate(fmu, "short")
    for s in (long, short):
        set_(s, r=0.02, y=0.0)
    long.doStep(0.0, 0.1 + 0.1 + 0.1)
    for k in range(3):
        short.doStep(k * H, H)
    assert get(long, *PIFC_OUT) == get(short, *PIFC_OUT)


@pytest.mark.parametrize("name", ["pifc", "planner"])
def test_a_step_that_is_no_whole_multiple_is_refused_and_changes_nothing(fmu_dir, host, name):
    fmu = fmu_path(fmu_dir, name)
    refused, twin = host.instantiate(fmu, "refused"), host.instantiate(fmu, "twin")
    inputs = {"r": 0.02, "y": 0.001} if name == "pifc" else {"x": 9.99, "y": 1.0, "theta": 0.5}
    outputs = PIFC_OUT if name == "pifc" else PLANNER_OUT
    for s in (refused, twin):
        set_(s, **inputs)
        s.doStep(0.0, H)
    with pytest.raises(FMICallException) as e:
        refused.doStep(H, 0.25)
    # pythonfmu returns fmi2Discard for a refused step; the FMU's loader makes it fmi2Error.
    assert e.value.status in (2, 3)
    assert ("communication step 0.25 s (2.5 h) at t = 0.1 s is not a whole multiple of the sampling period h = 0.1 s "
            "within 3.5e-10 s: this component samples at h and accepts N h (N = 1, 2, ...); the nearest allowed steps "
            "are 0.2 s or 0.3 s") in host.text()
    assert get(refused, *outputs) == get(twin, *outputs)
    # the instance is still usable: a whole run on it, equal to the twin that was never refused
    t = H
    for k in range(1, 300):
        step = H if k % 7 else 2 * H
        for s in (refused, twin):
            set_(s, **inputs)
            s.doStep(t, step)
        t += step
        assert get(refused, *outputs) == get(twin, *outputs)
    refused.terminate()


def initialized_pifc():
    s = slave_class(COMPONENTS["pifc"])(instance_name="C-1")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    return s


@pytest.mark.parametrize("step, nearest", [
    (0.05, "the nearest allowed steps are 0.1 s"),
    (0.15, "the nearest allowed steps are 0.1 s or 0.2 s"),
    (0.1 * (1 + 1e-7), "the nearest allowed steps are 0.1 s or 0.2 s"),
    (1.05, "the nearest allowed steps are 1 s or 1.1 s"),
    (0.0, "the nearest allowed steps are 0.1 s"),
    (-0.1, "the nearest allowed steps are 0.1 s"),
    (math.inf, "the nearest allowed steps are 0.1 s"),
    (math.nan, "the nearest allowed steps are 0.1 s"),
])
def test_refusal_names_the_step_h_and_the_nearest_allowed_steps(step, nearest):
    s = initialized_pifc()
    with pytest.raises(StepRefused, match=re.escape(f"communication step {step!r} s") + r"( \([0-9.e+-]+ h\))? "
                                          r"at t = 0.0 s is not a whole multiple of the sampling "
                                          r"period h = 0.1 s.*" + nearest + "$"):
        samples_in_step(step, 0.1)
    assert s.do_step(0.0, step) is False
    assert s.u == 0.0  # nothing sampled


@pytest.mark.parametrize("step, n", [(0.1, 1), (0.2, 2), (0.1 * 3, 3), (1.6, 16), (0.1 * (1 + 1e-10), 1),
                                     (1200.0, 12000)])
def test_whole_multiples_within_the_tolerance_give_their_number_of_samples(step, n):
    assert samples_in_step(step, 0.1) == n


# Steps of hosts that accumulate their time (OMSimulator, fmuCheck: t += h, then what is left to the stop time).
ACCUMULATED = 0.0
for _ in range(2000):
    ACCUMULATED += 0.1  # 199.99999999999292


@pytest.mark.parametrize("step, t, n", [
    (200.0 - ACCUMULATED, ACCUMULATED, 0),  # OMSimulator's last step at 200 s: 7.08e-12 s, no sample
    (0.0999999998, 999.9000000002, 1),  # its last step at 1000 s: 2e-10 s short, within 1e-9 of the time
    (0.1 - 5e-7, 999.9, 1),  # 1e-9 of 1000 s is 1e-6 s
    (0.2 + 5e-7, 999.8, 2),
    (0.09999999999999998, 3.0, 1),  # fmusim's differences of output times
])
def test_a_step_within_1e_9_of_the_time_is_n_h(step, t, n):
    assert samples_in_step(step, 0.1, t) == n


@pytest.mark.parametrize("step, t", [
    (0.1 - 2e-6, 999.9),  # beyond 1e-9 of 1000 s
    (1e-12, 0.0),  # at the start no step is a remainder: too small for a sample
    (0.05, 1000.0),
])
def test_a_step_beyond_the_tolerance_of_the_time_is_refused(step, t):
    with pytest.raises(StepRefused, match=re.escape(f"communication step {step!r} s (")):
        samples_in_step(step, 0.1, t)


def test_a_remainder_step_changes_neither_the_outputs_nor_the_state():
    s = initialized_pifc()
    t = 0.0
    for _ in range(10):  # 0.1 added 10 times: 0.9999999999999999
        s.r, s.y = 0.02, 0.01 * t
        assert s.do_step(t, 0.1) is True
        t += 0.1
    before = ([getattr(s, n) for n in PIFC_OUT], s.block.get_state())
    s.r, s.y = 0.5, -0.3  # inputs that would move a sample
    assert s.do_step(t, 1.0 - t) is True and 0 < 1.0 - t < 1e-15
    assert ([getattr(s, n) for n in PIFC_OUT], s.block.get_state()) == before
    assert s.do_step(1.0, 0.1) is True and s.u != before[0][0]  # the next step samples again
