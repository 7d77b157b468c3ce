"""A refused call is fmi2Error with a log line, and the instance goes on as if it had not been made.

Each mistake a host can make is made on one instance, in turn; the same instance then completes a
run that must equal a run of a fresh instance that saw no mistake.
"""

import math

import pytest
from fmpy.fmi1 import FMICallException
from hypothesis import given
from hypothesis import strategies as st

from conftest import get, set_
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.fmi2 import REFUSAL_VR
from wmr_cosim.components.fmu_slave import assigner

FMI_ERROR = 3


def refused(host, call, *args, message):
    with pytest.raises(FMICallException) as caught:
        call(*args)
    assert caught.value.status == FMI_ERROR, f"{call.__name__} gave status {caught.value.status}"
    assert message in host.text(), host.text()


def pifc_run(s, steps=50):
    out = []
    for k in range(steps):
        set_(s, r=0.02, y=0.0003 * k)
        s.doStep(k * 0.1, 0.1)
        out.append(get(s, "u", "r_f", "e"))
    return out


def test_every_mistake_is_an_error_and_the_instance_completes_its_run(fmu_dir, host):
    fmu = fmu_path(fmu_dir, "pifc")
    s = host.instance(fmu, "C-1")
    vr = s.vr
    # before initialization
    refused(host, s.doStep, 0.0, 0.1, message="fmi2DoStep is not allowed in instantiated")
    refused(host, s.exitInitializationMode, message="fmi2ExitInitializationMode is not allowed in instantiated")
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    refused(host, s.enterInitializationMode, message="fmi2EnterInitializationMode is not allowed in initialization mode")
    refused(host, s.setReal, [vr["mode"]], [1.0], message="fmi2SetReal: variable mode (valueReference")
    refused(host, s.setInteger, [vr["beta"]], [4], message="fmi2SetInteger: variable beta (valueReference")
    refused(host, s.getReal, [9999], message="fmi2GetReal: no variable has valueReference 9999")
    refused(host, s.getInteger, [REFUSAL_VR], message=f"no variable has valueReference {REFUSAL_VR}")
    refused(host, s.setReal, [vr["u"]], [1.0], message="fmi2SetReal: u is an output: it cannot be set")
    refused(host, s.setReal, [vr["K_P"]], [1.0], message="K_P is a calculated parameter: it cannot be set")
    refused(host, s.setBoolean, [0], [True], message="fmi2SetBoolean: no Boolean variable has valueReference 0")
    refused(host, s.getString, [0], message="fmi2GetString: no String variable has valueReference 0")
    # parameters refused at initialization leave it in initialization mode, to be put right
    s.setReal([vr["beta"]], [0.5])
    refused(host, s.exitInitializationMode, message="beta = 0.5 is not allowed: it must be > 1")
    s.setReal([vr["beta"]], [4.0])
    s.exitInitializationMode()
    # in step mode
    refused(host, s.setReal, [vr["beta"]], [5.0],
            message="fmi2SetReal: parameter beta is fixed: it cannot change after initialization")
    refused(host, s.setupExperiment, 0.0, message="fmi2SetupExperiment is not allowed in step mode")
    refused(host, s.doStep, 0.0, 0.05, message="communication step 0.05 s (0.5 h) at t = 0.0 s is not a whole multiple of the sampling period h = 0.1 s")
    refused(host, s.doStep, 0.0, -0.1, message="the step must be finite and > 0")
    refused(host, s.doStep, 0.0, math.nan, message="the step must be finite and > 0")
    set_(s, r=math.nan)
    refused(host, s.doStep, 0.0, 0.1, message="input r = nan at t = 0 s is not finite")
    assert not s.fatal
    fresh = host.instantiate(fmu, "fresh")
    assert pifc_run(s) == pifc_run(fresh)


def test_a_diverged_planner_refuses_the_step_and_can_be_restored_to_a_good_state(fmu_dir, host):
    p = host.instantiate(fmu_path(fmu_dir, "planner"), "planner")
    before = get(p, "x_r", "y_r", "v_r", "theta_r")
    set_(p, x=40.0)
    refused(host, p.doStep, 0.0, 0.1, message="exceeds max_tracking_error = 5 m")
    assert get(p, "x_r", "y_r") == before[:2]
    set_(p, x=10.0)
    p.doStep(0.0, 0.1)  # the host put the robot back: the planner goes on
    assert get(p, "v_r")[0] > 0


def test_errors_reach_a_host_that_did_not_turn_logging_on(fmu_dir, host):
    """Warnings and errors are always logged; FMI leaves the rest to the host's choice."""
    fmu = fmu_path(fmu_dir, "plant")
    s = host.instance(fmu, "plant")
    s.setDebugLogging(False, [])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    refused(host, s.setReal, [s.vr["k_p1"]], [2.0], message="parameter k_p1 is fixed")


def test_lists_of_value_references_a_host_alternates_each_reach_their_own_variables(fmu_dir, host):
    """The slaves keep the last list of value references and its accessor beside their cache: a
    host that alternates lists (other variables, another order, one of them) gets each its own."""
    s = host.instantiate(fmu_path(fmu_dir, "pifc"), "C")
    vr = s.vr
    for k in range(5):
        s.setReal([vr["r"], vr["y"]], [0.02, 0.001 * k])
        assert s.getReal([vr["r"], vr["y"]]) == [0.02, 0.001 * k]
        s.setReal([vr["y"]], [0.002 * k])
        assert s.getReal([vr["y"], vr["r"]]) == [0.002 * k, 0.02]
        assert s.getReal([vr["r"], vr["y"]]) == [0.02, 0.002 * k]
        s.doStep(k * 0.1, 0.1)
        u, e, r_f = s.getReal([vr["u"], vr["e"], vr["r_f"]])
        assert s.getReal([vr["e"], vr["u"]]) == [e, u]
        assert s.getReal([vr["e"]]) == [e]
        assert e == r_f - 0.002 * k  # the error the controller sees: filtered reference minus y
    refused(host, s.setReal, [vr["beta"]], [5.0],
            message="fmi2SetReal: parameter beta is fixed: it cannot change after initialization")


# Every code point but the surrogates, as st.text() draws by default; named so, hypothesis skips the table of
# Unicode's categories it builds for its default (1.2 s, kept in .hypothesis/, so in a fresh clone at every run).
ANY_CHARACTER = st.characters(exclude_categories=("Cs",))


@given(st.lists(st.text(ANY_CHARACTER, min_size=1, max_size=12), unique=True, max_size=8))
def test_the_slaves_assigner_sets_what_dict_update_of_zip_sets(names):
    """fmu_slave.assigner makes ``d[n0], d[n1], ... = values`` from the names' repr: any name is a key."""
    names = tuple(names)
    values = [float(i) + 0.5 for i in range(len(names))]
    d, expected = {"other": 1.0}, {"other": 1.0}
    assigner(names)(d, values)
    expected.update(zip(names, values))
    assert d == expected
    if names:
        with pytest.raises(ValueError):
            assigner(names)(d, values + [0.0])  # one value too many is a bug of the caller, never dropped


@pytest.mark.parametrize("name", ["plant", "pifc"])
def test_a_get_or_set_of_no_variables_does_nothing_and_is_ok(fmu_dir, host, name):
    """FMI 2.0 allows nvr = 0; the plant has no Integer at all (a get of none was fatal)."""
    s = host.instantiate(fmu_path(fmu_dir, name), "empty")
    assert s.getInteger([]) == [] and s.getReal([]) == []
    s.setReal([], [])
    s.setInteger([], [])
    s.doStep(0.0, 0.1)
    assert s.getInteger([]) == []
