"""SSP reader and writer on a small hand-made system: schema validity, round trips, fmpy's reader."""

import math
import os
import shutil
import zipfile

import pytest
from fmpy.ssp.ssd import read_ssd
from lxml import etree

from wmr_cosim.core.errors import UserError
from wmr_cosim.orchestrator.algorithms import ALGORITHMS
from wmr_cosim.ssp.common import NAMESPACES
from wmr_cosim.ssp.model import (MASTER_ANNOTATION, OSP_ANNOTATION, Component, Connection, Connector,
                                 MasterSettings, ParameterValue, SystemStructure)
from wmr_cosim.ssp.schema import SSD_SCHEMA, SSV_SCHEMA, schema_dir
from wmr_cosim.ssp.read import open_ssp, read_structure
from wmr_cosim.ssp.write import ssd_bytes, ssv_bytes, write_ssp

RESOURCES = {"resources/source.fmu": b"not really an FMU", "resources/sink.fmu": b"nor this"}


def official(name):
    """The SSP schema compiled afresh, independently of wmr_cosim.ssp.schema."""
    return etree.XMLSchema(file=f"{schema_dir()}/{name}")


def assert_valid(data, name):
    validator = official(name)
    assert validator.validate(etree.fromstring(data)), validator.error_log


def small_structure():
    """Two FMU components, both kinds of parameter binding, every value type, units and master settings."""
    typed = [
        ParameterValue("gain", "Real", 2.5, "m/s"),
        ParameterValue("tiny", "Real", 1e-300, "1"),
        ParameterValue("third", "Real", 1.0 / 3.0),
        ParameterValue("count", "Integer", -7),
        ParameterValue("enabled", "Boolean", True),
        ParameterValue("off", "Boolean", False),
        ParameterValue("label", "String", "a <b> & \"c\" 'd'"),
    ]
    source = Component(
        "source", "resources/source.fmu",
        connectors=[Connector("y", "output", "Real", "m/s"), Connector("n", "output", "Integer")],
        parameter_sets=[("source", typed, "resources/source.ssv"),
                        ("override", [ParameterValue("gain", "Real", -4.0, "m/s")], None)],
        description="makes a signal",
    )
    sink = Component(
        "sink", "resources/sink.fmu",
        connectors=[Connector("u", "input", "Real", "m/s"), Connector("k", "input", "Integer"),
                    Connector("p", "parameter", "Real", "s")],
        parameter_sets=[("inline", [ParameterValue("p", "Real", 0.25, "s")], None)],
    )
    return SystemStructure(
        name="small", system_name="pair", description="a source feeding a sink",
        components=[source, sink],
        connections=[Connection("source", "y", "sink", "u"), Connection("source", "n", "sink", "k")],
        start_time=1.0, stop_time=11.5,
        master=MasterSettings(step_size=0.05, algorithm="jacobi", order=["sink", "source"]),
        units={"1": {}, "m/s": {"m": 1, "s": -1}, "s": {"s": 1}, "km/h": {"m": 1, "s": -1, "factor": 1 / 3.6}},
    )


@pytest.fixture
def archive(tmp_path):
    path = tmp_path / "small.ssp"
    write_ssp(small_structure(), path, RESOURCES)
    return path


def test_written_documents_are_valid_ssp_1_0(archive):
    with zipfile.ZipFile(archive) as z:
        assert sorted(z.namelist()) == sorted(["SystemStructure.ssd", "resources/source.ssv", *RESOURCES])
        assert_valid(z.read("SystemStructure.ssd"), SSD_SCHEMA)
        assert_valid(z.read("resources/source.ssv"), SSV_SCHEMA)
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    inline = root.findall(".//ssd:ParameterValues/ssv:ParameterSet", NAMESPACES)
    assert [s.get("name") for s in inline] == ["override", "inline"]
    for element in inline:  # SSD 1.0 leaves ParameterValues unchecked (lax): check them against SSV
        assert official(SSV_SCHEMA).validate(element)


def test_round_trip_keeps_everything(archive):
    assert read_structure(archive) == small_structure()


def test_values_keep_their_python_types(archive):
    source = read_structure(archive).component("source")
    values = {e.name: e for e in source.parameter_sets[0][1]}
    assert values["third"].value == 1.0 / 3.0 and values["tiny"].value == 1e-300
    assert type(values["count"].value) is int and values["count"].value == -7
    assert values["enabled"].value is True and values["off"].value is False
    assert values["label"].value == "a <b> & \"c\" 'd'" and values["label"].type == "String"
    assert (values["gain"].unit, values["third"].unit, values["count"].unit) == ("m/s", None, None)


def test_non_finite_reals_round_trip(tmp_path):
    entries = [ParameterValue("a", "Real", math.inf), ParameterValue("b", "Real", -math.inf),
               ParameterValue("c", "Real", math.nan)]
    data = ssv_bytes("odd", entries)
    assert_valid(data, SSV_SCHEMA)
    (tmp_path / "odd.ssv").write_bytes(data)
    component = Component("c", "c.fmu", parameter_sets=[("odd", entries, "odd.ssv")])
    structure = SystemStructure("x", "y", components=[component])
    (tmp_path / "SystemStructure.ssd").write_bytes(ssd_bytes(structure))
    values = [e.value for e in read_structure(tmp_path).component("c").parameter_sets[0][1]]
    assert values[:2] == [math.inf, -math.inf] and math.isnan(values[2])


@pytest.mark.parametrize("name", list(ALGORITHMS))
def test_every_algorithm_of_the_table_is_written_and_read_back(tmp_path, name):
    structure = small_structure()
    structure.master.algorithm = name
    write_ssp(structure, tmp_path / "one.ssp", RESOURCES)
    assert read_structure(tmp_path / "one.ssp").master.algorithm == name


def test_later_binding_overrides_earlier(archive):
    source = read_structure(archive).component("source")
    assert [(name, origin) for name, _, origin in source.parameter_sets] == [
        ("source", "resources/source.ssv"), ("override", None)]
    parameters = source.parameters()
    assert parameters["gain"].value == -4.0  # the inline set, bound after the .ssv
    assert parameters["count"].value == -7  # only in the .ssv


def test_fmpy_reads_the_archive(archive):
    description = read_ssd(str(archive))  # validates against the SSD and SSV schemas itself
    assert description.name == "small" and description.version == "1.0"
    assert [c.name for c in description.system.elements] == ["source", "sink"]
    assert [(c.startElement, c.startConnector, c.endElement, c.endConnector)
            for c in description.system.connections] == [("source", "y", "sink", "u"), ("source", "n", "sink", "k")]
    sets = [s for b in description.system.elements[0].parameterBindings for s in b.parameterValues]
    assert [s.name for s in sets] == ["source", "override"]
    gain = next(p for p in sets[0].parameters if p.name == "gain")
    assert (gain.type, float(gain.value), gain.unit) == ("Real", 2.5, "m/s")
    assert {u.name: (u.m, u.s) for u in description.units}["km/h"] == (1, -1)


def test_units_are_defined_where_they_are_used(archive):
    with zipfile.ZipFile(archive) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
        ssv_root = etree.fromstring(z.read("resources/source.ssv"))
    defined = {u.get("name") for u in root.iterfind("ssd:Units/ssc:Unit", NAMESPACES)}
    used = {t.get("unit") for t in root.iterfind(".//ssd:Connector/ssc:Real", NAMESPACES)}
    used |= {t.get("unit") for t in root.iterfind(".//ssv:Real", NAMESPACES)}
    assert used == {"m/s", "s"} and used <= defined
    ssv_defined = {u.get("name") for u in ssv_root.iterfind("ssv:Units/ssc:Unit", NAMESPACES)}
    ssv_used = {t.get("unit") for t in ssv_root.iterfind(".//ssv:Real", NAMESPACES)} - {None}
    assert ssv_used == ssv_defined == {"m/s", "1"}


def test_step_size_is_written_for_libcosim_and_for_us(archive):
    with zipfile.ZipFile(archive) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    annotations = root.findall("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation", NAMESPACES)
    assert [a.get("type") for a in annotations] == [OSP_ANNOTATION, MASTER_ANNOTATION]
    # libcosim matches on the prefixed names and iterates all children of osp:Algorithm
    algorithm = annotations[0][0]
    assert (algorithm.prefix, etree.QName(algorithm).localname, dict(algorithm.attrib)) == ("osp", "Algorithm", {})
    assert [(c.prefix, etree.QName(c).localname, dict(c.attrib)) for c in algorithm] == [
        ("osp", "FixedStepAlgorithm", {"baseStepSize": "0.05"})]
    assert dict(annotations[1][0].attrib) == {"stepSize": "0.05", "algorithm": "jacobi", "order": "sink source"}


def test_without_master_settings_there_are_no_annotations(tmp_path):
    structure = small_structure()
    structure.master = MasterSettings()
    root = etree.fromstring(ssd_bytes(structure))
    assert root.find("ssd:DefaultExperiment/ssd:Annotations", NAMESPACES) is None
    assert root.find("ssd:DefaultExperiment", NAMESPACES).attrib == {"startTime": "1.0", "stopTime": "11.5"}
    write_ssp(structure, tmp_path / "a.ssp", RESOURCES)
    assert read_structure(tmp_path / "a.ssp").master == MasterSettings()


def test_osp_step_size_is_used_when_ours_gives_none(tmp_path):
    structure = small_structure()
    structure.master = MasterSettings(step_size=0.2)
    source = structure.components[0]
    source.parameter_sets = [(name, entries, None) for name, entries, _ in source.parameter_sets]  # SSD only
    text = ssd_bytes(structure).decode()
    start = text.index(f'<ssc:Annotation type="{MASTER_ANNOTATION}">')
    end = text.index("</ssc:Annotation>", start) + len("</ssc:Annotation>")
    (tmp_path / "SystemStructure.ssd").write_text(text[:start] + text[end:])
    assert read_structure(tmp_path).master == MasterSettings(step_size=0.2)
    # ours wins over the OSP value
    (tmp_path / "SystemStructure.ssd").write_text(text.replace('stepSize="0.2"', 'stepSize="0.4"'))
    assert read_structure(tmp_path).master.step_size == 0.4


def test_folder_and_ssd_file_inputs(archive, tmp_path):
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(archive) as z:
        z.extractall(folder)
    for path in (folder, folder / "SystemStructure.ssd"):
        with open_ssp(path) as package:
            assert package.structure == small_structure()
            assert package.root == folder.resolve()
            fmu = package.resolve("resources/sink.fmu")
            assert fmu == folder.resolve() / "resources" / "sink.fmu" and fmu.read_bytes() == b"nor this"


def test_archive_is_unpacked_only_while_open(archive):
    with open_ssp(archive) as package:
        fmu = package.resolve("resources/source.fmu")
        assert fmu.is_absolute() and fmu.read_bytes() == b"not really an FMU"
        assert package.resolve("resources/source.ssv").is_file()
    assert not package.root.exists()


def test_resolve_names_the_component(tmp_path):
    structure = small_structure()
    structure.components[1].source = "resources/missing.fmu"
    write_ssp(structure, tmp_path / "m.ssp", {**RESOURCES, "resources/missing.fmu": b""})
    with zipfile.ZipFile(tmp_path / "m.ssp") as z, zipfile.ZipFile(tmp_path / "model.ssp", "w") as out:
        for name in z.namelist():
            if name != "resources/missing.fmu":
                out.writestr(name, z.read(name))
    with open_ssp(tmp_path / "model.ssp") as package:
        assert package.resolve("resources/source.fmu").is_file()
        with pytest.raises(UserError) as e:
            package.resolve("resources/missing.fmu")
        assert str(e.value) == (f"{tmp_path / 'model.ssp'}: component 'sink' refers to resources/missing.fmu, "
                                "which is not in the archive")
        for outside in ("../small.ssp", "/etc/passwd", "file:///etc/passwd", "resources/../../x"):
            with pytest.raises(UserError, match="only relative paths inside the folder of the SSD"):
                package.resolve(outside)


def test_an_empty_system_round_trips(tmp_path):
    structure = SystemStructure("empty", "nothing")
    data = ssd_bytes(structure)
    assert_valid(data, SSD_SCHEMA)
    (tmp_path / "SystemStructure.ssd").write_bytes(data)
    assert read_structure(tmp_path) == structure


@pytest.mark.parametrize("break_it, message", [
    (lambda s: setattr(s.components[0].connectors[0], "kind", "sideways"), "as written line"),
    (lambda s: s.components[0].parameter_sets[0][1].append(ParameterValue("half", "Integer", 0.5)), "'half'"),
    (lambda s: s.components[0].parameter_sets[0][1].append(ParameterValue("flag", "Boolean", "false")), "'flag'"),
    (lambda s: s.components[0].parameter_sets[0][1].append(ParameterValue("e", "Enumeration", "x")), "'e'"),
    (lambda s: s.connections.append(Connection("source", "nope", "sink", "u")), "source.nope"),
    (lambda s: s.connections.append(Connection("ghost", "y", "sink", "u")), "ghost.y"),
    (lambda s: s.units.pop("s"), "unit 's'"),
    (lambda s: s.units.update({"m/s": {"furlong": 1}}), "furlong"),
    (lambda s: setattr(s.master, "algorithm", "euler"), "euler"),
    (lambda s: setattr(s.master, "step_size", 0.0), "step size"),
    (lambda s: setattr(s.master, "order", ["source", "ghost"]), "ghost"),
    (lambda s: s.components.append(Component("sink", "resources/sink.fmu")), "two components"),
    (lambda s: setattr(s.components[1], "type", "application/x-ssp-package"), "x-ssp-package"),
])
def test_writer_refuses_what_it_cannot_write_validly(tmp_path, break_it, message):
    structure = small_structure()
    break_it(structure)
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        write_ssp(structure, tmp_path / "bad.ssp", RESOURCES)
    assert list(tmp_path.iterdir()) == []


def test_writer_needs_every_fmu_among_the_resources(tmp_path):
    with pytest.raises(ValueError, match="'sink' refers to resources/sink.fmu"):
        write_ssp(small_structure(), tmp_path / "a.ssp", {"resources/source.fmu": b""})
    with pytest.raises(UserError, match="no such file"):
        write_ssp(small_structure(), tmp_path / "a.ssp", {**RESOURCES, "resources/sink.fmu": tmp_path / "none.fmu"})
    with pytest.raises(ValueError, match="not a relative path"):
        write_ssp(small_structure(), tmp_path / "a.ssp", {**RESOURCES, "../evil": b""})
    with pytest.raises(ValueError, match="written twice"):
        write_ssp(small_structure(), tmp_path / "a.ssp", {**RESOURCES, "resources/source.ssv": b""})
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_the_previous_archive(archive, monkeypatch):
    before = archive.read_bytes()
    local = archive.parent / "big.bin"
    local.write_bytes(b"x" * 1000)

    def broken_copy(source, target):
        target.write(b"half")
        raise OSError("disk full")

    monkeypatch.setattr(shutil, "copyfileobj", broken_copy)
    with pytest.raises(OSError, match="disk full"):
        write_ssp(small_structure(), archive, {**RESOURCES, "resources/big.bin": local})
    assert archive.read_bytes() == before
    assert sorted(p.name for p in archive.parent.iterdir()) == ["big.bin", "small.ssp"]


def test_same_structure_gives_the_same_bytes(tmp_path):
    write_ssp(small_structure(), tmp_path / "a.ssp", RESOURCES)
    write_ssp(small_structure(), tmp_path / "b.ssp", RESOURCES)
    assert (tmp_path / "a.ssp").read_bytes() == (tmp_path / "b.ssp").read_bytes()


def test_an_archives_fmus_are_unpacked_once_per_process_while_the_archive_stands(paper_ssp, tmp_path):
    """A sweep reads its archive for every run: its FMUs (3 MB each) come out once, and again when the archive
    is another file; the limits hold for every read."""
    import shutil

    from wmr_cosim.archive import UnpackLimits
    from wmr_cosim.core.errors import UserError
    from wmr_cosim.ssp.read import open_ssp

    ssp = shutil.copyfile(paper_ssp, tmp_path / "paper_case.ssp")

    def fmu_file(limits=None):
        with open_ssp(ssp, limits) as package:
            return package.resolve(package.structure.component("plant").source)

    first = fmu_file()
    assert fmu_file() == first and first.is_file()
    with pytest.raises(UserError, match="more than the limit of 1.0 MiB per member"):
        fmu_file(UnpackLimits(member=1024 * 1024))
    replaced = tmp_path / "new.ssp"
    shutil.copyfile(paper_ssp, replaced)
    os.replace(replaced, ssp)  # another file at the same path
    again = fmu_file()
    assert again != first and again.read_bytes() == first.read_bytes()
