"""SSP 2.0: the paper case over the FMI 3.0 FMUs, valid against the official SSP 2.0 schemas,
read back by pyssp-standard and by us as the same system as its SSP 1.0 archive."""

import hashlib
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from wmr_cosim.core.errors import UserError
from wmr_cosim.ssp.schema import SSD_SCHEMA, SSV_SCHEMA, schema_dir
from wmr_cosim.ssp.read import read_structure

SSC = "{http://ssp-standard.org/SSP1/SystemStructureCommon}"
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"


@pytest.fixture(scope="module")
def ssp2(fmu3_dir):
    return fmu3_dir / "paper_case.ssp"


def documents(ssp):
    with zipfile.ZipFile(ssp) as z:
        return {n: etree.fromstring(z.read(n)) for n in z.namelist() if n.endswith((".ssd", ".ssv"))}


def test_the_kept_schemas_are_the_ones_pyssp_standard_ships():
    import pyssp_standard

    shipped = Path(pyssp_standard.__file__).parent / "resources" / "ssp2"
    kept = sorted(Path(schema_dir("2.0")).glob("*.xsd"))
    assert [p.name for p in kept] == sorted(["SystemStructureCommon.xsd", "SystemStructureDescription.xsd",
                                             "SystemStructureParameterMapping.xsd",
                                             "SystemStructureParameterValues.xsd",
                                             "SystemStructureSignalDictionary.xsd"])
    for path in kept:
        assert hashlib.sha256(path.read_bytes()).digest() == hashlib.sha256((shipped / path.name).read_bytes()).digest()
        assert "Version: 2.0" in path.read_text()


def test_every_document_is_valid_ssp_2_0_and_names_fmi3_types(ssp2):
    validators = {".ssd": etree.XMLSchema(file=f"{schema_dir('2.0')}/{SSD_SCHEMA}"),
                  ".ssv": etree.XMLSchema(file=f"{schema_dir('2.0')}/{SSV_SCHEMA}")}
    docs = documents(ssp2)
    assert len(docs) == 6
    for name, root in docs.items():
        validator = validators[name[-4:]]
        assert validator.validate(root), (name, validator.error_log)
        assert root.get("version") == "2.0"
        tags = {element.tag for element in root.iter()}
        assert not tags & {f"{SSC}Real", f"{SSC}Integer", f"{SSV}Real", f"{SSV}Integer"}, name
        assert tags & {f"{SSC}Float64", f"{SSV}Float64"}, name
    # and SSP 1.0's schema refuses them: they are not SSP 1.0 documents
    ssd_1 = etree.XMLSchema(file=f"{schema_dir()}/{SSD_SCHEMA}")
    assert not ssd_1.validate(docs["SystemStructure.ssd"])


def test_pyssp_standard_reads_it_back(ssp2, paper_ssp):
    """pyssp-standard opens the archive, checks the SSD and every SSV against its SSP 2.0 schemas
    (the XSD 1.1 ones, with assertions), and finds the system of the SSP 1.0 archive: its elements,
    connections, stop time and parameters with their SSP 2.0 types."""
    from pyssp_standard.ssp import SSP

    ours = read_structure(paper_ssp)
    with SSP(ssp2, mode="r") as ssp:
        with ssp.system_structure as ssd:
            ssd.__check_compliance__()
            assert ssd.version == "2.0" and ssd.identifier == "ssd2_11"
            assert [c.name for c in ssd.system.elements] == [c.name for c in ours.components]
            assert [(c.start_element, c.start_connector, c.end_element, c.end_connector)
                    for c in ssd.system.connections] == [
                (c.start_element, c.start_connector, c.end_element, c.end_connector) for c in ours.connections]
            assert float(ssd.default_experiment.stop_time) == ours.stop_time
        values = {}
        for ssv in ssp.ssv:
            with ssv:
                ssv.__check_compliance__()
                assert ssv.identifier == "ssv2"
                # pyssp-standard 0.9.1 reads the type names of SSP 2.0 but holds values of SSP 1.0's only
                values[ssv.file_path.stem] = {p["name"]: p["type_name"] for p in ssv.parameters}
    for component in ours.components:
        expected = {e.name: {"Real": "Float64", "Integer": "Int32"}[e.type] for e in component.parameters().values()}
        assert values[component.name] == expected


def test_we_read_it_as_the_ssp_1_0_system(ssp2, paper_ssp):
    two, one = read_structure(ssp2), read_structure(paper_ssp)
    assert (two.version, one.version) == ("2.0", "1.0")
    assert two == one  # all but the version


def edited(ssp, tmp_path, old, new):
    """The archive with its SSD edited (text ``old`` replaced by ``new``)."""
    with zipfile.ZipFile(ssp) as z:
        members = {n: z.read(n) for n in z.namelist()}
    text = members["SystemStructure.ssd"].decode()
    assert old in text
    members["SystemStructure.ssd"] = text.replace(old, new, 1).encode()
    target = tmp_path / "edited.ssp"
    with zipfile.ZipFile(target, "w") as z:
        for n, data in members.items():
            z.writestr(n, data)
    return target


def test_an_ssp_1_0_document_with_fmi3_types_is_refused(ssp2, tmp_path):
    bad = edited(ssp2, tmp_path, 'version="2.0"', 'version="1.0"')
    with pytest.raises(UserError, match=r"SystemStructure.ssd line \d+: .*Float64.*not expected"):
        read_structure(bad)


def test_a_type_the_orchestrator_does_not_run_is_refused_by_name(ssp2, tmp_path):
    bad = edited(ssp2, tmp_path, '<ssc:Float64 unit="m"/>', '<ssc:Float32 unit="m"/>')
    with pytest.raises(UserError, match="connector 'x' of component 'planner' is of type Float32, which is not"):
        read_structure(bad)
