"""Tests written against mutants of wmr_cosim/ssp that the suite let live (docs/mutation.md).

The structures are the paper case's (wmr_cosim.ssp.paper_case) or made from it here; expected
values come from the declarations (wmr_cosim.components) or the SSP 1.0 documents' rules, not
from the writer under test.
"""

import dataclasses

import pytest
from lxml import etree

from wmr_cosim.components.registry import COMPONENTS
from wmr_cosim.core import paper_case
from wmr_cosim.ssp import ssp2, systems, write
from wmr_cosim.ssp.common import NAMESPACES
from wmr_cosim.ssp.model import Connector
from wmr_cosim.ssp.paper_case import PAPER_CASE, paper_case_structure, write_paper_case


def test_an_ssp2_document_is_checked_under_its_own_name():
    seen = []
    data = ssp2._converted(write.ssv_bytes("gains", []), "parameter set 'gains' (SSP 2.0)",
                           lambda root, where, error: seen.append((where, error)))
    assert seen == [("parameter set 'gains' (SSP 2.0) as written", ValueError)]
    assert b'version="2.0" name="gains"' in data  # SSP 2.0 keeps SSP 1.0's namespaces (ssp2.py)


def test_the_paper_case_carries_its_step_size_and_algorithm():
    master = paper_case_structure().master
    assert master.step_size == paper_case.H == 0.1 and master.algorithm == PAPER_CASE.algorithm


def test_a_unit_only_an_earlier_component_uses_must_be_defined_too():
    structure = paper_case_structure()
    # rad/s: only the planner's and the plant's connectors and parameters use it, not the last element's
    assert "rad/s" not in {c.unit for c in structure.components[-1].connectors}
    units = {name: unit for name, unit in structure.units.items() if name != "rad/s"}
    with pytest.raises(ValueError, match="uses unit 'rad/s', which the structure's units do not define"):
        write.ssd_bytes(dataclasses.replace(structure, units=units))


def test_the_ssd_defines_the_unit_of_every_real_connector_and_no_other():
    root = etree.fromstring(write.ssd_bytes(paper_case_structure()))
    defined = {u.get("name") for u in root.iterfind("ssd:Units/ssc:Unit", NAMESPACES)}
    declared = {v.unit for name, *_ in PAPER_CASE.elements.values() for v in COMPONENTS[name].variables
                if v.causality in ("input", "output")}
    assert defined == declared - {None}


def test_only_a_real_connector_has_a_unit_in_the_ssd():
    structure = paper_case_structure()
    plant = structure.components[3]
    plant.connectors.append(Connector("count", "output", "Integer", "m"))
    root = etree.fromstring(write.ssd_bytes(structure))
    (count,) = root.iterfind("ssd:System/ssd:Elements/ssd:Component[@name='plant']/ssd:Connectors/"
                             "ssd:Connector[@name='count']/ssc:Integer", NAMESPACES)
    assert count.get("unit") is None


def test_an_archive_up_to_date_is_not_written_again_and_over_fmi_2_unless_told(fmu_dir):
    again = write_paper_case(fmu_dir)
    assert again.built is False and again.path == fmu_dir / "paper_case.ssp"
    assert systems.write_system(PAPER_CASE, fmu_dir).built is False  # the same SSP 1.0 archive
