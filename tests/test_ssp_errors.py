"""Bad SSP input: each problem is one UserError line naming the file and what is wrong.

The documents are written out by hand here, so these tests do not depend on the writer.
"""

import zipfile

import pytest

from wmr_cosim.core.errors import UserError
from wmr_cosim.ssp.read import open_ssp, read_structure

NAMESPACES = (
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
    'xmlns:wmr="urn:wmr-cosim:ssp:master:1" '
    'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"'
)

# {slots} are filled per test.
SSD = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription {NAMESPACES} name="t" version="1.0">
  <ssd:System name="s">
    <ssd:Elements>
      {{before}}
      <ssd:Component name="a" source="resources/a.fmu"{{a_attributes}}>
        <ssd:Connectors>
          <ssd:Connector name="y" kind="output"><ssc:Real unit="m"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding{{binding_attributes}}>
            {{binding}}
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" source="resources/b.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real unit="m"/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      {{after}}
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection{{connection}}>{{transformation}}</ssd:Connection>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit></ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="10">
    <ssd:Annotations>
      {{annotations}}
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""

INLINE = """<ssd:ParameterValues><ssv:ParameterSet version="1.0" name="a">
              <ssv:Parameters><ssv:Parameter name="g"><ssv:Real value="{value}"/></ssv:Parameter></ssv:Parameters>
            </ssv:ParameterSet></ssd:ParameterValues>"""

SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="a">
  <ssv:Parameters>
    <ssv:Parameter name="g"><ssv:Real value="{value}"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""

MASTER = '<ssc:Annotation type="org.wmr-cosim.master"><wmr:Master {attributes}/></ssc:Annotation>'
OSP = ('<ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>'
       '<osp:FixedStepAlgorithm baseStepSize="{step}"/></osp:Algorithm></ssc:Annotation>')

DEFAULTS = {
    "before": "", "after": "", "a_attributes": "", "binding_attributes": "", "binding": INLINE.format(value=2.0),
    "connection": ' startElement="a" startConnector="y" endElement="b" endConnector="u"', "transformation": "",
    "annotations": MASTER.format(attributes='stepSize="0.5"'),
}


def ssd_text(**slots):
    return SSD.format(**{**DEFAULTS, **slots})


def line_of(text, fragment):
    """The (1-based) line of the last occurrence of ``fragment`` in ``text``."""
    return text[:text.rindex(fragment)].count("\n") + 1


def make_ssp(path, ssd=None, members=None):
    """A zip holding SystemStructure.ssd (unless ``ssd`` is False) and ``members``."""
    with zipfile.ZipFile(path, "w") as z:
        if ssd is not False:
            z.writestr("SystemStructure.ssd", ssd if ssd is not None else ssd_text())
        for name, data in (members or {}).items():
            z.writestr(name, data)
    return path


def error_of(path):
    with pytest.raises(UserError) as e:
        read_structure(path)
    message = str(e.value)
    assert "\n" not in message and message.strip() == message
    return message


def test_the_template_itself_reads(tmp_path):
    structure = read_structure(make_ssp(tmp_path / "ok.ssp"))
    assert [c.name for c in structure.components] == ["a", "b"]
    assert structure.component("a").parameters()["g"].value == 2.0
    assert (structure.start_time, structure.stop_time, structure.master.step_size) == (0.0, 10.0, 0.5)


def test_missing_file_or_folder(tmp_path):
    assert error_of(tmp_path / "nope.ssp") == f"{tmp_path / 'nope.ssp'}: no such file or folder"


def test_not_a_zip(tmp_path):
    (tmp_path / "text.ssp").write_text("hello")
    assert error_of(tmp_path / "text.ssp") == f"{tmp_path / 'text.ssp'}: not an SSP archive (not a zip file)"


def test_archive_without_ssd(tmp_path):
    path = make_ssp(tmp_path / "empty.ssp", ssd=False, members={"resources/a.fmu": b""})
    assert error_of(path) == f"{path}: the archive has no SystemStructure.ssd"


def test_folder_without_ssd(tmp_path):
    assert error_of(tmp_path) == f"{tmp_path}: the folder has no SystemStructure.ssd"


@pytest.mark.parametrize("member", ["../evil", "resources/../../evil", "/etc/evil", "..\\evil", "C:/evil"])
def test_member_paths_leaving_the_archive_are_refused(tmp_path, member):
    path = make_ssp(tmp_path / "evil.ssp", members={member: b"owned"})
    message = error_of(path)
    assert message.startswith(f"{path}: member {member!r} has an absolute path or a '..' component")
    assert not (tmp_path / "evil").exists() and not (tmp_path.parent / "evil").exists()


def test_malformed_xml(tmp_path):
    text = ssd_text().replace("</ssd:Connectors>", "</ssd:Connector>", 1)
    message = error_of(make_ssp(tmp_path / "m.ssp", text))
    assert message.startswith(f"{tmp_path / 'm.ssp'}: SystemStructure.ssd line 9: not well-formed XML: ")


def test_schema_violation_names_the_line(tmp_path):
    text = ssd_text(after="<ssd:Foo/>")
    message = error_of(make_ssp(tmp_path / "paper.ssp", text))
    assert message == (f"{tmp_path / 'paper.ssp'}: SystemStructure.ssd line {line_of(text, '<ssd:Foo/>')}: Element "
                       "'{http://ssp-standard.org/SSP1/SystemStructureDescription}Foo': This element is not expected.")


def test_further_violations_are_counted(tmp_path):
    text = ssd_text().replace('kind="output"', 'kind="out"').replace('kind="input"', 'kind="in"')
    message = error_of(make_ssp(tmp_path / "m.ssp", text))
    assert "SystemStructure.ssd line 8: " in message and "'out'" in message
    assert message.endswith("(and 1 further error)")


def test_wrong_root_element(tmp_path):
    message = error_of(make_ssp(tmp_path / "m.ssp", SSV.format(value=1)))
    assert "line 2: " in message and "No matching global declaration available for the validation root" in message


def test_inline_parameter_set_is_checked_against_the_ssv_schema(tmp_path):
    text = ssd_text(binding=INLINE.format(value="fast"))
    message = error_of(make_ssp(tmp_path / "m.ssp", text))
    assert message.startswith(f"{tmp_path / 'm.ssp'}: SystemStructure.ssd line {line_of(text, 'fast')}: ")
    assert "'fast' is not a valid value of the atomic type 'xs:double'" in message


def test_ssv_binding_reads_and_is_checked(tmp_path):
    slots = {"binding_attributes": ' source="resources/a.ssv"', "binding": ""}
    good = make_ssp(tmp_path / "good.ssp", ssd_text(**slots), {"resources/a.ssv": SSV.format(value="1e3")})
    assert read_structure(good).component("a").parameter_sets == [
        ("a", read_structure(good).component("a").parameter_sets[0][1], "resources/a.ssv")]
    assert read_structure(good).component("a").parameters()["g"].value == 1000.0
    bad = make_ssp(tmp_path / "bad.ssp", ssd_text(**slots), {"resources/a.ssv": SSV.format(value="x")})
    message = error_of(bad)
    assert message.startswith(f"{bad}: resources/a.ssv line 4: ") and "'x'" in message


def test_missing_ssv(tmp_path):
    path = make_ssp(tmp_path / "m.ssp", ssd_text(binding_attributes=' source="resources/gone.ssv"', binding=""))
    assert error_of(path) == (f"{path}: the parameter binding of component 'a' refers to resources/gone.ssv, "
                              "which is not in the archive")


def test_missing_ssv_next_to_an_ssd_file(tmp_path):
    (tmp_path / "model.ssd").write_text(ssd_text(binding_attributes=' source="gone.ssv"', binding=""))
    assert error_of(tmp_path / "model.ssd") == (f"{tmp_path / 'model.ssd'}: the parameter binding of component 'a' "
                                                "refers to gone.ssv, which does not exist")


NESTED = ('<ssd:System name="inner"><ssd:Elements><ssd:Component name="c" source="resources/c.fmu"/>'
          '</ssd:Elements></ssd:System>')


CONNECTION, BINDING, COMPONENT_A = "<ssd:Connection ", "<ssd:ParameterBinding", '<ssd:Component name="a"'


@pytest.mark.parametrize("slots, at, expected", [
    ({"after": NESTED}, 'name="inner"', "nested system 'inner' is not supported"),
    ({"before": '<ssd:SignalDictionaryReference name="bus" dictionary="d"/>'}, "SignalDictionaryReference",
     "SignalDictionaryReference 'bus' is not supported"),
    ({"transformation": '<ssc:LinearTransformation factor="2"/>'}, CONNECTION,
     "connection a.y -> b.u has a LinearTransformation, which is not supported"),
    ({"transformation": '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
                        '</ssc:BooleanMappingTransformation>'}, CONNECTION, "has a BooleanMappingTransformation"),
    ({"connection": ' startConnector="y" endElement="b" endConnector="u"'}, CONNECTION,
     "connection y -> b.u involves a connector of the system, which is not supported"),
    ({"connection": ' startElement="a" startConnector="y" endConnector="u"'}, CONNECTION,
     "connection a.y -> u involves a connector of the system"),
    ({"connection": ' startElement="a" startConnector="z" endElement="b" endConnector="u"'}, CONNECTION,
     "connection a.z -> b.u: component 'a' declares no connector 'z'"),
    ({"connection": ' startElement="q" startConnector="y" endElement="b" endConnector="u"'}, CONNECTION,
     "connection q.y -> b.u: there is no component 'q'"),
    ({"binding_attributes": ' prefix="a."'}, BINDING,
     "parameter binding of component 'a' has prefix 'a.', which is not supported"),
    ({"binding": '<ssd:ParameterMapping source="resources/map.ssm"/>', "binding_attributes": ' source="x.ssv"'},
     BINDING, "has a ParameterMapping, which is not supported"),
    ({"binding_attributes": ' sourceBase="component" source="x.ssv"', "binding": ""}, BINDING,
     "sourceBase='component'"),
    ({"binding": ""}, BINDING, "has neither a source nor one inline ssv:ParameterSet"),
    ({"a_attributes": ' type="application/x-ssp-package"'}, COMPONENT_A,
     "component 'a' is of type application/x-ssp-package, which is not supported"),
    ({"a_attributes": ' implementation="ModelExchange"'}, COMPONENT_A, "ModelExchange implementation"),
    ({"after": '<ssd:Component name="a" source="resources/a.fmu"/>'}, COMPONENT_A, "two elements are named 'a'"),
])
def test_unsupported_features_are_refused(tmp_path, slots, at, expected):
    text = ssd_text(**slots)
    message = error_of(make_ssp(tmp_path / "m.ssp", text))
    assert message.startswith(f"{tmp_path / 'm.ssp'}: SystemStructure.ssd line {line_of(text, at)}: "), message
    assert expected in message, message


@pytest.mark.parametrize("annotations, expected", [
    (MASTER.format(attributes='algorithm="euler"'), "algorithm 'euler' is not one of gauss-seidel, jacobi"),
    (MASTER.format(attributes='stepSize="-0.1"'), "stepSize = -0.1 is not allowed: it must be > 0"),
    (MASTER.format(attributes='stepSize="0"'), "stepSize = 0 is not allowed: it must be > 0"),
    (MASTER.format(attributes='stepSize="fast"'), "stepSize = 'fast' is not a number"),
    (MASTER.format(attributes='stepSize="inf"'), "stepSize = inf is not allowed: it must be a finite number"),
    (MASTER.format(attributes='stepsize="0.1"'), "unknown attribute 'stepsize'"),
    (MASTER.format(attributes='order="a c"'), "order names 'c', which is not a component"),
    (MASTER.format(attributes='order="a b a"'), "order names 'a' twice"),
    (MASTER.format(attributes='order=" "'), "order is empty"),
    ('<ssc:Annotation type="org.wmr-cosim.master"><wmr:Slave/></ssc:Annotation>', "must hold one element"),
    (MASTER.format(attributes="") * 2, "two org.wmr-cosim.master annotations"),
    (OSP.format(step="-1"), "annotation com.opensimulationplatform: baseStepSize = -1 is not allowed"),
])
def test_bad_master_annotation(tmp_path, annotations, expected):
    text = ssd_text(annotations=annotations)
    message = error_of(make_ssp(tmp_path / "m.ssp", text))
    assert message.startswith(f"{tmp_path / 'm.ssp'}: SystemStructure.ssd line {line_of(text, annotations)}: "), message
    assert expected in message, message


def test_good_master_annotation(tmp_path):
    annotations = OSP.format(step="0.25") + MASTER.format(attributes='algorithm="jacobi" order="b a"')
    master = read_structure(make_ssp(tmp_path / "m.ssp", ssd_text(annotations=annotations))).master
    assert (master.step_size, master.algorithm, master.order) == (0.25, "jacobi", ["b", "a"])


def test_stop_before_start(tmp_path):
    text = ssd_text().replace('stopTime="10"', 'stopTime="-1"')
    assert "stopTime -1 is before startTime 0" in error_of(make_ssp(tmp_path / "m.ssp", text))


def test_missing_fmu_is_reported_by_resolve(tmp_path):
    with open_ssp(make_ssp(tmp_path / "model.ssp", members={"resources/a.fmu": b""})) as package:
        assert package.resolve("resources/a.fmu").is_file()
        with pytest.raises(UserError) as e:
            package.resolve("resources/b.fmu")
    assert str(e.value) == (f"{tmp_path / 'model.ssp'}: component 'b' refers to resources/b.fmu, "
                            "which is not in the archive")
