"""One declaration per component: the registry, the in-process run of any declared system, a new component.

The in-process run steps the components' blocks; the co-simulation steps the FMUs that wrap
the same blocks behind pythonfmu, the loader and fmpy. On a system that is not Fig. 3 the two
must still agree to the bit (same operations in the same order), and both must match a loop
written here from the core functions alone.
"""

import ast
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import wmr_cosim
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.registry import COMPONENTS, NAMES, component_of_model
from wmr_cosim.core.errors import UserError
from wmr_cosim.core.pifc import PIFuzzyController
from wmr_cosim.core.plant import lag_integrator_response
from wmr_cosim.orchestrator.simulate import simulate_ssp
from wmr_cosim.ssp.systems import SystemDeclaration, write_system

# C-1 alone on the plant's velocity: r held at its start value 1 m/s (an input left unconnected).
VELOCITY_LOOP = SystemDeclaration(
    ssp_name="velocity_loop.ssp", name="velocity_loop", system_name="velocity_loop",
    description="C-1 on the velocity of the plant", elements={
        "pifc_v": ("pifc", "C-1", {"ref_filter": 2}),
        "plant": ("plant", "the robot", {"x0": 0.0, "y0": 0.0, "theta0": 0.0}),
    },
    connections=(("pifc_v", "u", "plant", "u1"), ("plant", "v", "pifc_v", "y")),
    stop_time=30.0, step_size=0.1,
)


@pytest.fixture(scope="module")
def velocity_ssp(fmu_dir, tmp_path_factory):
    folder = tmp_path_factory.mktemp("velocity_loop")  # not the build's folder: its contents are checked
    for name in ("pifc", "plant"):
        shutil.copy(fmu_path(fmu_dir, name), folder)
    return write_system(VELOCITY_LOOP, folder).path


def test_the_registry_lists_each_component_once_by_its_folder():
    assert NAMES == ("plant", "pifc", "planner", "disturbance", "is_positioning", "pedestrians")
    root = Path(wmr_cosim.__file__).parent / "components"
    assert sorted(p.parent.name for p in root.glob("*_fmu/component.py")) == sorted(f"{n}_fmu" for n in NAMES)
    for name, component in COMPONENTS.items():
        assert component.name == name and component.model_name == f"wmr_{name}"
        assert component_of_model(f"wmr_{name}", "here") is component


def test_an_unknown_model_is_refused_by_name():
    with pytest.raises(UserError, match=r"--in-process: element x: model 'other' is not a component of wmr-cosim "
                                         r"\(known: wmr_disturbance, wmr_is_positioning, wmr_pedestrians, wmr_pifc, wmr_planner, wmr_plant\)"):
        component_of_model("other", "--in-process: element x")


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_in_process_equals_the_cosimulation_on_a_system_other_than_fig3(velocity_ssp, algorithm):
    cosim = simulate_ssp(velocity_ssp, algorithm=algorithm)
    alone = simulate_ssp(velocity_ssp, algorithm=algorithm, in_process=True)
    assert alone.columns == cosim.columns and alone.order == cosim.order
    np.testing.assert_array_equal(alone.times, cosim.times)
    np.testing.assert_array_equal(alone.data, cosim.data)


def test_the_velocity_loop_matches_a_loop_of_the_core_functions(velocity_ssp):
    """C-1 sampling v at t_k, the plant's v integrating k_p u over [t_k, t_k+1] exactly (2)."""
    result = simulate_ssp(velocity_ssp, in_process=True)
    pifc = COMPONENTS["pifc"]
    values = {**pifc.defaults(), "ref_filter": 2}
    params = pifc.block.core(values)
    controller = PIFuzzyController(params)
    plant = COMPONENTS["plant"].parameter_defaults()
    v, a = 0.0, 0.0
    expected = [(0.0, 0.0)]
    for _ in range(300):
        u = controller.step(values["r"], v)
        v, a = lag_integrator_response(v, a, plant["k_p1"] * u, plant["T_sigma1"], 0.1)
        expected.append((u, v))
    got = np.column_stack([result.signal("pifc_v.u"), result.signal("plant.v")])
    # Same formulas, but the plant advances v through its own state update: round-off only.
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)
    assert abs(expected[-1][1] - 1.0) < 0.02  # v reached its reference: the loop is closed


def test_in_process_refuses_a_step_the_sampled_blocks_cannot_take(velocity_ssp):
    with pytest.raises(UserError, match=r"pifc_v: communication step 0.15 s \(1.5 h\) at t = 0.0 s is not a whole "
                                         r"multiple of the sampling period h = 0.1 s"):
        simulate_ssp(velocity_ssp, step_size=0.15, in_process=True)


def test_in_process_names_the_element_of_a_refused_parameter(velocity_ssp):
    with pytest.raises(UserError, match=r"^pifc_v: .*beta"):
        simulate_ssp(velocity_ssp, overrides=["pifc_v.beta=0.5"], in_process=True)


# -- a new component is one folder and one line ---------------------------------------------------

GAIN = '''
"""A gain y = k u, held over the step."""

from ..interface import Block, Component, parameter, real_input, real_output


class GainBlock(Block):
    @staticmethod
    def core(values):
        return float(values["k"])

    def __init__(self, values, start_time):
        self.k = self.core(values)
        self.y = self.k * values["u"]

    def outputs(self):
        return (self.y,)

    def advance(self, t, h, inputs):
        self.y = self.k * inputs[0]
        return (self.y,)


COMPONENT = Component("gain", "y = k u", (
    real_input("u", 0.5, "1", "input"),
    real_output("y", "1", "output", "continuous"),
    parameter("k", 3.0, "1", "gain"),
), GainBlock, 2.0, sampled=False)
'''

GAIN_REFERENCE = '''
from ..reference import ReferenceCase, default_core, sample_time


def reference_case():
    k, h, n = default_core("gain"), 0.5, 4
    inputs = [(sample_time(i, h), 0.5) for i in range(n + 1)]
    outputs = [(sample_time(i, h), k * 0.5) for i in range(n + 1)]
    return ReferenceCase("wmr_gain", 0.0, sample_time(n, h), h, (("u",), inputs), (("y",), outputs))
'''

MAKE = """
import sys
from wmr_cosim.components import readme
from wmr_cosim.components.build import build_fmu
from wmr_cosim.components.reference import write_reference_results
assert readme.__file__.startswith(sys.argv[2])
readme.main()
build_fmu("gain", sys.argv[1])
write_reference_results(sys.argv[1])
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
print("problems of wmr_gain.fmu:", validate_fmu(sys.argv[1] + "/wmr_gain.fmu"))
result = simulate_fmu(sys.argv[1] + "/wmr_gain.fmu", start_values={"k": 4.0, "u": 0.25})
print(repr(result["y"].tolist()))
"""


def test_a_new_component_is_one_folder_and_one_line(tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(Path(wmr_cosim.__file__).parent, root / "wmr_cosim", ignore=shutil.ignore_patterns("__pycache__"))
    folder = root / "wmr_cosim" / "components" / "gain_fmu"
    folder.mkdir()
    (folder / "__init__.py").write_text('"""The gain FMU."""\n')
    (folder / "component.py").write_text(textwrap.dedent(GAIN))
    (folder / "reference.py").write_text(textwrap.dedent(GAIN_REFERENCE))
    registry = root / "wmr_cosim" / "components" / "registry.py"
    text = registry.read_text()
    line = next(line for line in text.splitlines() if line.startswith("NAMES = ("))
    registry.write_text(text.replace(line, line[:-1] + ', "gain")'))
    out = tmp_path / "fmus"
    run = subprocess.run([sys.executable, "-c", MAKE, str(out), str(root)], cwd=root, capture_output=True,
                         text=True, env={**os.environ, "PYTHONPATH": str(root)}, timeout=120)
    assert run.returncode == 0, run.stderr
    y = ast.literal_eval(run.stdout.strip().splitlines()[-1])  # the FMU's output y, run by fmpy
    assert y and all(v == 4.0 * 0.25 for v in y)
    readme_text = (folder / "README.md").read_text()
    assert readme_text.startswith("# wmr_gain\n") and "| `k` | parameter | 1 | 3 | gain |" in readme_text
    assert "Run alone (`fmpy simulate wmr_gain.fmu`), the DefaultExperiment runs 2 s" in readme_text
    assert (out / "wmr_gain_ref.csv").read_text().splitlines()[1:] == [f"{0.5 * i:g},1.5" for i in range(5)]
    assert "problems of wmr_gain.fmu: []" in run.stdout
