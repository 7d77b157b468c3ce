"""The paper-case SSP (Fig. 3, docs/cosimulation.md): valid SSP 1.0, read by fmpy, and by us as written."""

import shutil
import zipfile

import pytest
from fmpy.ssp.ssd import read_ssd
from lxml import etree

from wmr_cosim.cli import main
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.registry import COMPONENTS
from wmr_cosim.core import paper_case
from wmr_cosim.core.errors import UserError
from wmr_cosim.ssp.model import MasterSettings
from wmr_cosim.ssp.paper_case import PARAMETER_SET, paper_case_structure, write_paper_case
from wmr_cosim.ssp.schema import SSD_SCHEMA, SSV_SCHEMA, schema_dir
from wmr_cosim.ssp.read import open_ssp, read_structure

ELEMENTS = ["planner", "pifc_v", "pifc_theta", "plant", "disturbance"]
FIG_3 = [
    ("plant", "x", "planner", "x"), ("plant", "y", "planner", "y"), ("plant", "theta", "planner", "theta"),
    ("planner", "v_r", "pifc_v", "r"), ("plant", "v", "pifc_v", "y"),
    ("planner", "theta_r", "pifc_theta", "r"), ("plant", "theta", "pifc_theta", "y"),
    ("pifc_v", "u", "plant", "u1"), ("pifc_theta", "u", "plant", "u2"),
    ("disturbance", "d1", "plant", "d1"), ("disturbance", "d2", "plant", "d2"),
]


@pytest.fixture(scope="module")
def out(tmp_path_factory, fmu_dir):
    """The session's FMUs copied into a folder of this module's own, where the SSP is written."""
    folder = tmp_path_factory.mktemp("paper_case")
    for fmu in fmu_dir.glob("*.fmu"):
        shutil.copy2(fmu, folder)
    assert write_paper_case(folder).built
    return folder


@pytest.fixture
def ssp(out):
    return out / "paper_case.ssp"


def test_every_xml_member_is_valid_ssp_1_0(ssp):
    validators = {".ssd": etree.XMLSchema(file=f"{schema_dir()}/{SSD_SCHEMA}"),
                  ".ssv": etree.XMLSchema(file=f"{schema_dir()}/{SSV_SCHEMA}")}
    with zipfile.ZipFile(ssp) as z:
        documents = [n for n in z.namelist() if n.endswith((".ssd", ".ssv"))]
        assert sorted(documents) == sorted(["SystemStructure.ssd"] + [f"resources/{e}.ssv" for e in ELEMENTS])
        for name in documents:
            validator = validators[name[-4:]]
            assert validator.validate(etree.fromstring(z.read(name))), (name, validator.error_log)


def test_archive_holds_each_fmu_once(ssp, out):
    with zipfile.ZipFile(ssp) as z:
        fmus = sorted(n for n in z.namelist() if n.endswith(".fmu"))
        assert fmus == sorted(f"resources/{fmu_path(out, k).name}" for k in ("plant", "pifc", "planner", "disturbance"))
        assert z.read("resources/wmr_pifc.fmu") == fmu_path(out, "pifc").read_bytes()
    structure = read_structure(ssp)
    assert [c.source for c in structure.components] == [
        "resources/wmr_planner.fmu", "resources/wmr_pifc.fmu", "resources/wmr_pifc.fmu", "resources/wmr_plant.fmu",
        "resources/wmr_disturbance.fmu"]


def test_fmpy_reads_the_paper_case(ssp):
    description = read_ssd(str(ssp))  # validating, the .ssv files included
    assert (description.name, description.system.name) == ("paper_case", "wmr_tracking")
    assert [c.name for c in description.system.elements] == ELEMENTS
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector)
            for c in description.system.connections] == FIG_3
    sets = {c.name: c.parameterBindings[0].parameterValues[0] for c in description.system.elements}
    assert {name: s.name for name, s in sets.items()} == {e: PARAMETER_SET for e in ELEMENTS}  # one set
    b_e = {name: next(p for p in sets[name].parameters if p.name == "B_e") for name in ("pifc_v", "pifc_theta")}
    assert (float(b_e["pifc_v"].value), float(b_e["pifc_theta"].value)) == (0.3, 0.45)
    n_obstacles = next(p for p in sets["planner"].parameters if p.name == "n_obstacles")
    assert (n_obstacles.type, n_obstacles.value) == ("Integer", "3")


def test_reading_gives_back_what_was_written(ssp):
    assert read_structure(ssp) == paper_case_structure()


def test_connectors_are_the_fmu_inputs_and_outputs(ssp):
    structure = read_structure(ssp)
    plant = structure.component("plant")
    assert [(c.name, c.kind, c.type, c.unit) for c in plant.connectors] == [
        (v.name, v.causality, "Real", v.unit) for v in COMPONENTS["plant"].variables if v.causality in ("input", "output")]
    assert [c.name for c in structure.component("pifc_theta").connectors] == ["r", "y", "u", "r_f", "e"]
    assert {c.unit for comp in structure.components for c in comp.connectors} - {None} <= set(structure.units)
    assert structure.units["m/s"] == {"m": 1, "s": -1}


def test_parameter_values_are_the_paper_case(ssp):
    structure = read_structure(ssp)
    values = {c.name: {k: v.value for k, v in c.parameters().items()} for c in structure.components}
    assert values["plant"]["theta0"] == paper_case.initial_heading()
    assert (values["plant"]["x0"], values["plant"]["y0"]) == paper_case.START
    assert [values["plant"][k] for k in ("v0", "a_v0", "omega0")] == [0.0, 0.0, 0.0]
    assert [values["planner"][f"obs{j}_{c}"] for j in (1, 2, 3) for c in "xyq"] == [
        7.0, 2.0, 0.2, 5.0, 7.0, 0.2, 1.0, 2.0, 0.1]
    assert (values["planner"]["x_goal"], values["planner"]["y_goal"], values["planner"]["q_goal"]) == (1.0, 11.0, -1.0)
    assert (values["planner"]["eps_x"], values["planner"]["speed"], values["planner"]["increment"]) == (0.2, 0.02, 0)
    for name, b_e in (("pifc_v", 0.3), ("pifc_theta", 0.45)):
        assert values[name] == {"beta": 4.0, "T_sigma": 1.0, "k_p": 1.0, "h": 0.1, "B_e": b_e, "m": 0.8, "n": 1.2,
                                "p": 1.4, "mode": 0, "ref_filter": 1}
    disturbance = values["disturbance"]
    assert (disturbance["delta1"], disturbance["delta2"], disturbance["n_steps"]) == (0.006, 0.09, 6)
    assert [disturbance[f"t_{j}"] for j in range(1, 7)] == [110.0, 220.0, 440.0, 550.0, 770.0, 880.0]
    assert [disturbance[f"w_{j}"] for j in range(1, 7)] == [1.0, -1.0, -1.0, 1.0, 1.0, -1.0]


def test_parameters_carry_the_type_of_the_fmu_variable_and_no_unit_of_their_own(ssp):
    """A binding without a unit is in the unit of its FMU variable: the writer repeats none."""
    structure = read_structure(ssp)
    types = {v.name: v.type for v in COMPONENTS["pifc"].variables}
    for entry in structure.component("pifc_v").parameter_sets[0][1]:
        assert (entry.type, entry.unit) == (types[entry.name], None)
        assert type(entry.value) is (int if entry.type == "Integer" else float)
    plant = structure.component("plant").parameters()
    assert {plant[n].unit for n in ("k_p1", "k_p2", "theta0")} == {None}
    assert structure.component("planner").parameters()["obs1_q"].unit is None


def test_default_experiment_and_master_settings(ssp):
    structure = read_structure(ssp)
    assert (structure.start_time, structure.stop_time) == (0.0, 1200.0)
    assert structure.master == MasterSettings(step_size=0.1, algorithm="gauss-seidel", order=None)


def test_unpacked_folder_works_like_the_archive(ssp, tmp_path):
    with zipfile.ZipFile(ssp) as z:
        z.extractall(tmp_path / "unpacked")
    with open_ssp(tmp_path / "unpacked") as package:
        assert package.structure == read_structure(ssp)
        assert package.resolve("resources/wmr_plant.fmu") == (tmp_path / "unpacked/resources/wmr_plant.fmu").resolve()


def test_rewritten_only_when_content_changes(out, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    before = (copy / "paper_case.ssp").read_bytes()
    assert not write_paper_case(copy).built
    assert write_paper_case(copy, force=True).built
    assert (copy / "paper_case.ssp").read_bytes() == before  # reproducible
    with zipfile.ZipFile(fmu_path(copy, "plant"), "a") as z:  # the plant FMU changes
        z.writestr("documentation/extra.txt", "changed")
    assert write_paper_case(copy).built
    with zipfile.ZipFile(copy / "paper_case.ssp") as z:
        assert z.read("resources/wmr_plant.fmu") == fmu_path(copy, "plant").read_bytes()
    assert not write_paper_case(copy).built


def test_missing_fmu_is_a_user_error(out, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    fmu_path(copy, "planner").unlink()
    with pytest.raises(UserError) as e:
        write_paper_case(copy)
    assert str(e.value) == f"{fmu_path(copy, 'planner')}: no such FMU; build the FMUs first (wmr-cosim build)"


def test_build_command_writes_the_ssp_then_keeps_it(cli_build):
    """The session's build (tests/conftest.py): two runs of the command on a folder that did not exist."""
    folder, lines = cli_build.folder, cli_build.first.lines
    assert cli_build.first.status == 0
    assert sum(line.endswith(".fmu (self-contained: carries its Python)") for line in lines) == len(COMPONENTS)
    assert lines[-2:] == [f"wrote {folder / 'paper_case.ssp'}", f"wrote {folder / 'intelligent_space.ssp'}"]
    assert read_structure(folder / "paper_case.ssp") == paper_case_structure()
    assert cli_build.second.status == 0
    assert cli_build.second.lines[-2:] == [f"up to date {folder / 'paper_case.ssp'}",
                                           f"up to date {folder / 'intelligent_space.ssp'}"]


def test_build_help_mentions_the_ssp(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "build the FMUs and the paper-case SSP" in capsys.readouterr().out
