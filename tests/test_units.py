"""Honest units: what the FMUs declare, and the wiring check that refuses joining two declared units that differ."""

import zipfile

import pytest
from lxml import etree

from wmr_cosim.cli import main
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.interface import UNITS
from wmr_cosim.components.registry import COMPONENTS
from wmr_cosim.core.errors import UserError
from wmr_cosim.orchestrator.system import load_system
from wmr_cosim.ssp.model import Connection
from wmr_cosim.ssp.paper_case import paper_case_structure, write_paper_case
from wmr_cosim.ssp.read import open_ssp
from wmr_cosim.ssp.write import write_ssp

# Every PI-FC variable whose value is in the units of the loop it serves, C-1 (m/s) or C-2 (rad).
IN_LOOP_UNITS = {"r", "y", "u", "r_f", "e", "k_p", "B_e", "K_P", "K_I", "B_de", "B_du"}


@pytest.fixture(scope="module")
def paper_ssp(fmu_dir):
    return write_paper_case(fmu_dir).path


def model_units(fmu):
    """Variable name -> the unit attribute of its Real element in modelDescription.xml (None: absent)."""
    with zipfile.ZipFile(fmu) as z:
        root = etree.fromstring(z.read("modelDescription.xml"))
    return {v.get("name"): v.find("Real").get("unit") for v in root.iter("ScalarVariable")
            if v.find("Real") is not None}, {u.get("name") for u in root.iter("Unit")}


def test_pifc_declares_no_unit_for_what_is_in_the_loop_units(fmu_dir):
    units, defined = model_units(fmu_path(fmu_dir, "pifc"))
    assert {name for name, unit in units.items() if unit is None} == IN_LOOP_UNITS
    assert {name: unit for name, unit in units.items() if unit is not None} == {
        "beta": "1", "T_sigma": "s", "h": "s", "m": "1", "n": "1", "p": "1", "lambda": "1"}
    assert defined == {"1", "s"}  # UnitDefinitions: the units used, no more
    assert {v.name: v.unit for v in COMPONENTS["pifc"].variables if v.type == "Real"} == units


def wiring(fmu_dir, tmp_path, change):
    """The paper case changed by ``change(structure)``, written with the same FMUs; its path."""
    structure = paper_case_structure()
    change(structure)
    fmus = {c.source: fmu_dir / c.source.removeprefix("resources/") for c in structure.components}
    path = tmp_path / "changed.ssp"
    write_ssp(structure, path, fmus)
    return path


def load(path):
    with open_ssp(path) as package:
        return load_system(package)


def reconnect(structure, old_start, end):
    """Feed the input ``end`` from ``old_start`` instead (both 'element.connector')."""
    target = tuple(end.split("."))
    structure.connections = [c for c in structure.connections if (c.end_element, c.end_connector) != target]
    structure.connections.append(Connection(*old_start.split("."), *target))


def declare(structure, end, unit):
    element, name = end.split(".")
    structure.component(element).connector(name).unit = unit
    structure.units.setdefault(unit, dict(UNITS[unit]))


def test_the_paper_case_passes_the_wiring_check(paper_ssp, fmu_dir):
    system = load(paper_ssp)
    assert len(system.links) == 11 and system.unconnected == []
    declared = {}
    for name in ("plant", "planner", "pifc", "disturbance"):
        declared[name] = model_units(fmu_path(fmu_dir, name))[0]
    element_type = {"plant": "plant", "planner": "planner", "pifc_v": "pifc", "pifc_theta": "pifc",
                    "disturbance": "disturbance"}
    joined = set()
    for (source, output), (target, input_) in ((link.source, link.target) for link in system.links):
        joined.add((declared[element_type[source]][output], declared[element_type[target]][input_]))
    # Equal units, or the PI-FC's undeclared ones on one side: no "1" joined to "m/s" any more.
    assert joined == {("m", "m"), ("rad", "rad"), ("m/s", None), ("rad", None), (None, "1"), ("1", "1")}


def test_joining_m_to_m_per_s_is_refused_naming_both_ends(paper_ssp, fmu_dir, tmp_path, capsys):
    def change(s):
        reconnect(s, "plant.x", "pifc_v.y")
        declare(s, "pifc_v.y", "m/s")  # the SSD says what the loop's unit is here

    path = wiring(fmu_dir, tmp_path, change)
    with pytest.raises(UserError) as error:
        load(path)
    assert str(error.value) == ("connection plant.x -> pifc_v.y: plant.x is in unit 'm', pifc_v.y in unit 'm/s'; "
                                "declared units must agree")
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--stop-time", "1", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "plant.x is in unit 'm', pifc_v.y in unit 'm/s'" in err
    assert "Traceback" not in err


def test_one_is_a_unit_like_any_other(paper_ssp, fmu_dir, tmp_path):
    # As the PI-FC declared its signals before: "1" joined to a velocity is refused, not let through.
    path = wiring(fmu_dir, tmp_path, lambda s: declare(s, "pifc_v.y", "1"))
    with pytest.raises(UserError, match=r"plant\.v is in unit 'm/s', pifc_v\.y in unit '1'"):
        load(path)


def test_an_end_without_a_unit_accepts_any(paper_ssp, fmu_dir, tmp_path):
    path = wiring(fmu_dir, tmp_path, lambda s: reconnect(s, "plant.x", "pifc_v.y"))
    system = load(path)  # m into the PI-FC's undeclared y: a (pointless) loop, but honest units
    assert (("plant", "x"), ("pifc_v", "y")) in [(link.source, link.target) for link in system.links]


def test_a_connector_unit_must_match_its_fmu_variable(paper_ssp, fmu_dir, tmp_path):
    path = wiring(fmu_dir, tmp_path, lambda s: declare(s, "plant.v", "m"))
    with pytest.raises(UserError) as error:
        load(path)
    assert str(error.value) == ("connection plant.v -> pifc_v.y: connector plant.v is declared in unit 'm' but "
                                "the FMU variable is in unit 'm/s'")
