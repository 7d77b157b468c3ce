"""FMU state (fmi2Get/Set/Free/Serialize/DeSerializeFMUstate) of the four FMUs, driven by fmpy.

The paper case is stepped here by a small Gauss-Seidel loop of its own over fmpy's API (the
orchestrator only sets it up): run to 300 s, take every instance's state, run to 600 s, put the
states back and run to 600 s again, then once more from the serialized states in instances that
were never initialized.  The three runs from 300 s must be bit-identical.
"""

import hashlib
import json
import math
import pickle
import struct
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from wmr_cosim.components.build import COMPONENTS, fmu_path
from wmr_cosim.components.fmi2 import slave_class
from wmr_cosim.orchestrator.master import Execution
from wmr_cosim.orchestrator.system import derive_order, load_system
from wmr_cosim.ssp.paper_case import write_paper_case
from wmr_cosim.ssp.read import open_ssp

from conftest import Host, get, set_

H = 0.1
K_SAVE, K_END = 3000, 6000  # 300 s and 600 s


class GaussSeidel:
    """Macro steps of h over fmpy instances: each element reads its inputs just before it steps."""

    def __init__(self, system, slaves):
        feeds = {link.target: link.source for link in system.links}
        self.plan = []
        self.columns = []
        for name in derive_order(system):
            e = system.element(name)
            inputs = [i for i in e.inputs if (name, i) in feeds]
            self.plan.append((slaves[name], [e.variables[i].valueReference for i in inputs],
                              [feeds[(name, i)] for i in inputs], [e.variables[o].valueReference for o in e.outputs],
                              [(name, o) for o in e.outputs]))
            self.columns += [(name, o) for o in e.outputs]
        self.values = {}
        self.read_outputs()

    def read_outputs(self):
        for slave, _, _, out_vr, keys in self.plan:
            self.values.update(zip(keys, slave.getReal(out_vr)))

    def run(self, k0, k1):
        """Steps k0 .. k1 - 1; returns the outputs after each, one row per step."""
        values = self.values
        rows = []
        for k in range(k0, k1):
            for slave, in_vr, sources, out_vr, keys in self.plan:
                if in_vr:
                    slave.setReal(in_vr, [values[s] for s in sources])
                slave.doStep(k * H, H)
                values.update(zip(keys, slave.getReal(out_vr)))
            rows.append([values[c] for c in self.columns])
        return np.array(rows)


@pytest.fixture(scope="module")
def paper_runs(fmu_dir, tmp_path_factory):
    """The three runs from 300 s to 600 s, and the serialized states taken at 300 s."""
    host = Host(tmp_path_factory.mktemp("fresh"))
    with open_ssp(write_paper_case(fmu_dir).path) as package:
        system = load_system(package)
        execution = Execution(system, H, 0.0, K_END * H, "gauss-seidel", derive_order(system))
        try:
            execution.setup()
            execution.initialize()  # the paper's parameters, initial values through the connections
            slaves = {name: s.fmu for name, s in execution.slaves.items()}
            loop = GaussSeidel(system, slaves)
            loop.run(0, K_SAVE)
            at_save = dict(loop.values)
            states = {name: s.getFMUstate() for name, s in slaves.items()}
            blobs = {name: s.serializeFMUstate(states[name]) for name, s in slaves.items()}
            untouched = {name: s.getFMUstate() for name, s in slaves.items()}  # serialized only at 600 s
            first = loop.run(K_SAVE, K_END)
            blobs_later = {name: s.serializeFMUstate(untouched[name]) for name, s in slaves.items()}
            for name, s in slaves.items():
                s.freeFMUstate(untouched[name])
            for name, s in slaves.items():
                s.setFMUstate(states[name])
            loop.read_outputs()
            restored = dict(loop.values)
            second = loop.run(K_SAVE, K_END)
            for name, s in slaves.items():
                s.freeFMUstate(states[name])

            fresh = {}
            for e in system.elements:  # instantiated, never initialized
                s = fresh[e.name] = host.instance(e.fmu_path, e.name)
                state = s.deSerializeFMUstate(blobs[e.name])
                s.setFMUstate(state)
                s.freeFMUstate(state)
            fresh_loop = GaussSeidel(system, fresh)
            fresh_restored = dict(fresh_loop.values)
            third = fresh_loop.run(K_SAVE, K_END)
            yield {"first": first, "second": second, "third": third, "at_save": at_save, "restored": restored,
                   "fresh_restored": fresh_restored, "blobs": blobs, "blobs_later": blobs_later,
                   "columns": loop.columns, "messages": host.text()}
        finally:
            execution.close()
            host.close()


def test_set_state_continues_the_paper_case_bit_identically(paper_runs):
    first, second = paper_runs["first"], paper_runs["second"]
    assert paper_runs["restored"] == paper_runs["at_save"]
    np.testing.assert_array_equal(second, first)
    # a real trajectory: the robot moves and both controllers act over the 300 s
    columns = paper_runs["columns"]
    x = first[:, columns.index(("plant", "x"))]
    assert np.ptp(x) > 1.0
    for c in (("pifc_v", "u"), ("pifc_theta", "u"), ("disturbance", "d1")):
        assert np.ptp(first[:, columns.index(c)]) > 0, c


def test_serialized_states_continue_in_fresh_instances_bit_identically(paper_runs):
    assert paper_runs["fresh_restored"] == paper_runs["at_save"]
    np.testing.assert_array_equal(paper_runs["third"], paper_runs["first"])
    assert "refused" not in paper_runs["messages"]


def test_a_state_is_a_copy_that_later_steps_leave_alone(paper_runs):
    assert paper_runs["blobs_later"] == paper_runs["blobs"]


def test_serialized_state_sizes(paper_runs):
    """A few hundred bytes each (the planner's reference samples are recomputed, not stored)."""
    sizes = {name: len(blob) for name, blob in paper_runs["blobs"].items()}
    assert all(200 < size < 2000 for size in sizes.values()), sizes


@pytest.mark.parametrize("name", list(COMPONENTS))
def test_model_descriptions_declare_the_state_capabilities(fmu_dir, name):
    cs = read_model_description(str(fmu_path(fmu_dir, name))).coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate


# -- refusals -----------------------------------------------------------------------------------

def refusal_status(fmu):
    """What fmi2SetFMUstate returns for a refused state.

    Through the FMU's loader (pythonfmu's library kept beside it) that is fmi2Error.
    pythonfmu 0.7 alone can return only fmi2OK for it, with the error logged: any Python
    exception there is fmi2Fatal and releases the instance.
    """
    model = read_model_description(str(fmu)).coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu) as z:
        has_loader = f"binaries/linux64/{model}_pythonfmu.so" in z.namelist()
    return 3 if has_loader else 0


def set_state_status(slave, state):
    try:
        slave.setFMUstate(state)
    except FMICallException as e:
        return e.status
    return 0


PLANT_OUT = ("x", "y", "theta", "v", "a_v", "omega")


def stepped_plant(host, name, steps=20):
    s = host.instantiate(fmu_path(host.fmu_dir, "plant"), name)
    for k in range(steps):
        set_(s, u1=0.01, u2=0.05, d1=0.0, d2=0.01)
        s.doStep(k * H, H)
    return s


def assert_unchanged_and_usable(refused, twin, k0=20, steps=50):
    """The refused instance equals its twin now and over a run on both."""
    assert get(refused, *PLANT_OUT) == get(twin, *PLANT_OUT)
    for k in range(k0, k0 + steps):
        for s in (refused, twin):
            set_(s, u1=0.02, u2=-0.03, d1=0.006, d2=0.0)
            s.doStep(k * H, H)
    assert get(refused, *PLANT_OUT) == get(twin, *PLANT_OUT)


@pytest.fixture
def plant_host(host, fmu_dir):
    host.fmu_dir = fmu_dir
    return host


def test_a_state_of_another_fmu_type_is_refused(plant_host):
    host = plant_host
    fmu = fmu_path(host.fmu_dir, "plant")
    pifc = host.instantiate(fmu_path(host.fmu_dir, "pifc"), "C-1")
    set_(pifc, r=0.02, y=0.0)
    pifc.doStep(0.0, H)
    foreign = pifc.getFMUstate()
    plant, twin = stepped_plant(host, "plant"), stepped_plant(host, "twin")
    assert set_state_status(plant, foreign) == refusal_status(fmu)
    assert ("fmi2SetFMUstate: state refused, the instance is unchanged: it is not a state this FMU handed out "
            "(another FMU's, one freed already, or none at all)") in host.text()  # the plant's loader knows its own
    # the same through bytes: deserialized by the plant, the slave reads whose it is
    state = plant.deSerializeFMUstate(pifc.serializeFMUstate(foreign))
    assert set_state_status(plant, state) == refusal_status(fmu)
    assert host.text().count("it is a state of wmr_pifc, not of wmr_plant") == 1
    plant.freeFMUstate(state)
    pifc.freeFMUstate(foreign)
    assert_unchanged_and_usable(plant, twin)


def reframe(blob, edit):
    """``blob`` with its JSON payload changed by ``edit`` and a valid checksum: the format as documented."""
    header, digest, payload = blob.split(b"\n", 2)
    content = json.loads(payload)
    edit(content)
    payload = json.dumps(content).encode()
    return header + b"\n" + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload


def _flip_a_digit(blob):
    i = blob.rindex(b"0.")  # a digit of a number in the payload
    return blob[:i] + (b"1" if blob[i:i + 1] != b"1" else b"2") + blob[i + 1:]


class _OpensAFile:
    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return open, (str(self.path), "w")


CORRUPTIONS = {
    "a changed digit": (_flip_a_digit, "the checksum does not match"),
    "cut short": (lambda b: b[: len(b) // 2], "the checksum does not match"),
    "empty": (lambda b: b"", "(0 bytes): it is not a wmr-cosim FMU state (no header)"),
    "not a state": (lambda b: b"\x00\xff garbage " * 9, "it is not a wmr-cosim FMU state (no header)"),
    "no JSON": (lambda b: b.split(b"\n")[0] + b"\n" + hashlib.sha256(b"{]").hexdigest().encode() + b"\n{]",
                "the serialized state is not readable"),
    "a text for a value": (lambda b: reframe(b, lambda c: c["values"].__setitem__(0, "1.0")),
                                 "its fields do not have the types of a state"),
    "a field missing": (lambda b: reframe(b, lambda c: c.pop("core")), "its fields are"),
    "another version": (lambda b: reframe(b, lambda c: c["variables"].__setitem__(0, "k_p9")),
                        "it was saved by another version of wmr_plant: the variables differ"),
    "a text in the core state": (lambda b: reframe(b, lambda c: c.__setitem__("core", ["x", 1, 2, 3, 4, 5])),
                                 "its core state holds something other than numbers"),
    "a core state of the wrong length": (lambda b: reframe(b, lambda c: c["core"].pop()),
                                         "it does not fit: the plant state has 6 values"),
    "an invalid parameter": (lambda b: reframe(b, lambda c: c["values"].__setitem__(2, -1.0)),
                             "it does not fit: T_sigma1 = -1 is not allowed: it must be > 0"),
}


@pytest.mark.parametrize("corruption", list(CORRUPTIONS))
def test_corrupted_bytes_are_refused(plant_host, corruption):
    host = plant_host
    fmu = fmu_path(host.fmu_dir, "plant")
    plant, twin = stepped_plant(host, "plant"), stepped_plant(host, "twin")
    source = stepped_plant(host, "source", steps=5)  # a different state
    good = source.getFMUstate()
    blob = source.serializeFMUstate(good)
    source.freeFMUstate(good)
    change, message = CORRUPTIONS[corruption]
    state = plant.deSerializeFMUstate(change(blob))  # no instance to log to: the set refuses it
    assert set_state_status(plant, state) == refusal_status(fmu)
    plant.freeFMUstate(state)
    assert "fmi2SetFMUstate: state refused, the instance is unchanged" in host.text()
    assert message in host.text()
    assert_unchanged_and_usable(plant, twin)


def test_a_pickle_in_the_bytes_is_never_run(plant_host, tmp_path):
    host = plant_host
    plant = stepped_plant(host, "plant")
    target = tmp_path / "made_by_unpickling"
    payload = pickle.dumps(_OpensAFile(target))
    framed = b"wmr-cosim FMU state 1\n" + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload
    for blob in (payload, framed):
        state = plant.deSerializeFMUstate(blob)
        set_state_status(plant, state)
        plant.freeFMUstate(state)
    assert not target.exists()
    assert host.text().count("state refused") == 2


def bits(values):
    return struct.pack(f"{len(values)}d", *values)


def test_floats_round_trip_exactly(plant_host):
    host = plant_host
    special = {"u1": -0.0, "u2": 5e-324, "d1": 0.1 + 0.2, "d2": -math.inf}
    plant = stepped_plant(host, "plant")
    set_(plant, **special)
    state = plant.getFMUstate()
    blob = plant.serializeFMUstate(state)
    plant.freeFMUstate(state)
    fresh = host.instance(fmu_path(host.fmu_dir, "plant"), "fresh")
    restored = fresh.deSerializeFMUstate(blob)
    fresh.setFMUstate(restored)
    fresh.freeFMUstate(restored)
    names = list(special) + list(PLANT_OUT)
    assert bits(get(fresh, *names)) == bits(get(plant, *names))
    assert bits(get(fresh, *special)) == bits(list(special.values()))


# -- the slave in-process, as pythonfmu runs it ---------------------------------------------------

PifcSlave = slave_class(COMPONENTS["pifc"])

def pifc_slave(name="C-1", **parameters):
    s = PifcSlave(instance_name=name)
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    for k, v in parameters.items():
        setattr(s, k, v)
    s.exit_initialization_mode()
    return s


def run_pifc(s, k0, k1):
    out = []
    for k in range(k0, k1):
        s.r, s.y = 0.02 + 0.01 * (k > 30), 0.0005 * k
        assert s.do_step(k * H, H)
        out.append((s.u, s.r_f, s.e))
    return out


def test_one_state_can_be_set_again_and_again():
    s = pifc_slave(ref_filter=2)
    run_pifc(s, 0, 20)
    state = s._get_fmu_state()
    first = run_pifc(s, 20, 60)
    for _ in range(3):
        assert s._set_fmu_state(state) is True and s.refused is False
        assert run_pifc(s, 20, 60) == first


def test_a_state_of_another_instance_brings_its_parameters():
    """C-2's state set on C-1 makes C-1 continue as C-2 (the core objects are rebuilt from B_e = 0.45)."""
    c1, c2 = pifc_slave("C-1"), pifc_slave("C-2", B_e=0.45)
    run_pifc(c1, 0, 10)
    run_pifc(c2, 0, 40)
    assert c1._set_fmu_state(c2._get_fmu_state())
    assert c1.B_e == 0.45
    assert run_pifc(c1, 40, 80) == run_pifc(c2, 40, 80)


def test_a_state_from_initialization_mode_makes_parameters_settable_again():
    s = PifcSlave(instance_name="C-1")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    before = s._get_fmu_state()
    s.exit_initialization_mode()
    run_pifc(s, 0, 10)
    beta = next(vr for vr, v in s.vars.items() if v.name == "beta")
    with pytest.raises(ValueError, match="parameter beta is fixed"):
        s.set_real([beta], [6.0])
    assert s._set_fmu_state(before) and not s.initialized
    s.set_real([beta], [6.0])
    s.exit_initialization_mode()
    assert run_pifc(s, 0, 30) == run_pifc(pifc_slave(beta=6.0), 0, 30)


@pytest.mark.parametrize("name, value, message", [
    ("mode", 1.5, "mode = 1.5 is not a value of the Integer variable mode"),
    ("mode", 2**31, "mode = 2147483648 is not a value of the Integer variable mode"),  # not an fmi2Integer
    ("beta", 2**60, "beta = 1152921504606846976 is not a value of the Real variable beta"),
    ("mode", True, "its fields do not have the types of a state"),
])
def test_a_value_its_variable_cannot_hold_is_refused(name, value, message):
    s = pifc_slave()
    run_pifc(s, 0, 10)
    blob = s._fmu_state_to_bytes(s._get_fmu_state())
    bad = reframe(blob, lambda c: c["values"].__setitem__(c["variables"].index(name), value))
    before = s._get_fmu_state()
    assert s._set_fmu_state(s._fmu_state_from_bytes(bad)) is False and s.refused
    assert message in s.log_queue[-1].msg
    assert before.values == s._get_fmu_state().values
    assert s._set_fmu_state(before) and not s.refused  # the flag says what the last call did
