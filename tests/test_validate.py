"""``wmr-cosim validate``: what build makes passes, and each kind of broken copy is named with its file."""

import io
import json
import zipfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wmr_cosim.cli import main
from wmr_cosim.components.loader.elf import oldest_glibc
from wmr_cosim.components.build import COMPONENTS, FINGERPRINT_MEMBER, fmu_path
from wmr_cosim.validation import (LOADER_CONFIG, LOADER_KEYS, PLAIN_STRUCTURED_NAME, _fmu_problems, loader_problems,
                                  validate_fmu)


def rewrite(source, target, drop=(), replace=None, add=None):
    """A copy of the zip ``source`` at ``target`` without ``drop``, with members replaced or added
    (``replace``: member -> function of its text, ``add``: member -> bytes)."""
    replace, add = replace or {}, add or {}
    # level 1: the copy is read once, and the default level 6 only makes it slower to write
    with zipfile.ZipFile(source) as z, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as out:
        for name in z.namelist():
            if name in drop or any(name.startswith(d) for d in drop if d.endswith("/")):
                continue
            data = z.read(name)
            if name in replace:
                data = replace[name](data.decode()).encode()
            out.writestr(name, data)
        for name, data in add.items():
            out.writestr(name, data)
    return target


def run(capsys, *paths):
    status = main(["validate", *map(str, paths)])
    captured = capsys.readouterr()
    return status, captured.out.splitlines(), captured.err.splitlines()


def with_loader(source, target, config=None, library=True):
    """A copy of a built FMU with only the given interpreter loader's members (the loader itself is
    the FMU's .so): pythonfmu's library beside it when ``library``, the loader's config when given."""
    with zipfile.ZipFile(source) as z:
        identifier = next(
            n for n in z.namelist() if n.startswith("binaries/linux64/") and not n.endswith("_pythonfmu.so")
        )[len("binaries/linux64/"):-3]
    library_member = f"binaries/linux64/{identifier}_pythonfmu.so"
    add = {}
    if library:  # pythonfmu's library as built (validate checks it is a whole ELF file)
        with zipfile.ZipFile(source) as z:
            add[library_member] = z.read(library_member)
    if config is not None:
        add[LOADER_CONFIG] = json.dumps(config).encode()
    return rewrite(source, target, drop=(library_member, LOADER_CONFIG, "binaries/linux64/python/"), add=add)


LOADER = {"libpython": "/usr/lib/x86_64-linux-gnu/libpython3.11.so.1.0", "python": "/usr/bin/python3.11"}


# -- what build makes ------------------------------------------------------------------------------


def test_every_artefact_build_makes_passes(fmu_dir, paper_ssp, capsys):
    status, out, err = run(capsys, fmu_dir)
    assert [line for line in out if ": OK (" not in line] == [] and (status, err) == (0, [])
    names = sorted([f"{COMPONENTS[n].model_name}.fmu" for n in COMPONENTS] + ["paper_case.ssp", "intelligent_space.ssp"])
    assert sorted(line.split(": OK")[0].rsplit("/", 1)[-1] for line in out) == names


def test_validation_never_loads_the_binary(fmu_dir, tmp_path):
    """A binary that no loader could open is read, not loaded: validate names it, and runs no code of it."""
    fmu = fmu_path(fmu_dir, "plant")
    binary = "binaries/linux64/wmr_plant.so"
    broken = rewrite(fmu, tmp_path / fmu.name, drop=(binary,), add={binary: b"not a library"})
    assert validate_fmu(broken).problems == validate_fmu(fmu).problems + [f"{binary} is 13 bytes, not an ELF file"]


# -- broken FMUs -----------------------------------------------------------------------------------


def test_an_fmu_without_binaries(fmu_dir, tmp_path, capsys):
    broken = rewrite(fmu_path(fmu_dir, "pifc"), tmp_path / "wmr_pifc.fmu", drop=("binaries/",))
    status, out, _ = run(capsys, broken)
    assert status == 1
    assert f"{broken}: no binary for linux64 (binaries/linux64/wmr_pifc.so)" in out


def test_an_fmu_with_a_bad_model_description(fmu_dir, tmp_path, capsys):
    broken = rewrite(fmu_path(fmu_dir, "plant"), tmp_path / "wmr_plant.fmu",
                     replace={"modelDescription.xml": lambda text: text.replace("</ModelVariables>", "", 1)})
    status, out, _ = run(capsys, broken)
    assert status == 1 and out and all(line.startswith(f"{broken}: modelDescription.xml: ") for line in out)


# -- fmpy's validation, its check of the names by a regular expression where that decides ------------


def fmpy_rejects(names):
    """The names of ``names`` that fmpy's own check of structured names refuses."""
    from types import SimpleNamespace

    from fmpy.validation import _validate_variable_names

    md = SimpleNamespace(variableNamingConvention="structured",
                         modelVariables=[SimpleNamespace(name=name, sourceline=1) for name in names])
    problems = _validate_variable_names(md)
    return [name for name in names if any(p.startswith(f'"{name}" (line 1) is not a legal') for p in problems)]


# The expression with each repetition bounded: the names stay short, fmpy's parser taking 0.5 ms a character.
SHORT_PLAIN_NAME = PLAIN_STRUCTURED_NAME.pattern.replace("*", "{0,3}").replace("+", "{1,3}")
# What the expression can match is ASCII: told so, hypothesis skips the table of Unicode's categories
# it builds otherwise (1.2 s, kept in .hypothesis/, so in a fresh clone at every run).
ASCII = st.characters(codec="ascii")


@settings(max_examples=15, deadline=None)  # each example builds fmpy's Earley parser anew (17 ms)
@given(st.lists(st.from_regex(SHORT_PLAIN_NAME, fullmatch=True, alphabet=ASCII), min_size=1, max_size=15))
def test_every_plain_structured_name_is_one_fmpys_grammar_accepts(names):
    assert all(PLAIN_STRUCTURED_NAME.fullmatch(name) for name in names)
    assert fmpy_rejects(names) == []


def test_the_names_left_to_fmpy():
    # both refuse these; the quoted names fmpy accepts, and judges itself
    refused = ["1x", "x.", ".x", "a..b", "a[]", "a[1,]", "a[-1]", "a b", "der(x", "der(x,)", "der(1x)", "x\n", "é"]
    quoted = ["'x y'", "a.'b c'[2]", "der('q',1)"]
    assert fmpy_rejects(refused + quoted) == refused
    assert not any(PLAIN_STRUCTURED_NAME.fullmatch(name) for name in refused + quoted)
    plain = ["x", "_x9", "a.b[1,20].c", "der(x)", "der(a.b[3],2)", "der", "der.x"]
    assert all(PLAIN_STRUCTURED_NAME.fullmatch(name) for name in plain) and fmpy_rejects(plain) == []


def test_every_name_of_this_projects_fmus_is_plain(fmu_dir, fmu3_dir):
    """So that fmpy's parser of names is never run on them (the planner's 84 names cost 80 ms)."""
    from fmpy import read_model_description

    for folder in (fmu_dir, fmu3_dir):
        for name in COMPONENTS:
            md = read_model_description(str(fmu_path(folder, name)), validate=False)
            assert md.variableNamingConvention == "structured"
            assert [v.name for v in md.modelVariables if not PLAIN_STRUCTURED_NAME.fullmatch(v.name)] == []


def _break_plant(text, how):
    return {
        "schema": lambda: text.replace('name="x" ', 'name="x" bogus="1" ', 1),
        "structure": lambda: text.replace("<Outputs>", "<Outputs><Unknown index=\"1\"/>", 1),
        "refused name": lambda: text.replace('name="x" ', 'name="1x" ', 1),
        "quoted name": lambda: text.replace('name="x" ', "name=\"'x p'\" ", 1),
        "start": lambda: text.replace('<Real start="0.01" unit="1"/>', '<Real unit="1"/>', 1),
    }[how]()


@pytest.mark.parametrize("how", ["schema", "structure", "refused name", "quoted name", "start", "backslash"])
def test_the_problems_are_fmpys_own(fmu_dir, tmp_path, how):
    """What fmpy.validate_fmu says, from a file and from the bytes of one (an FMU inside an SSP)."""
    from fmpy.validation import validate_fmu as fmpy_validate_fmu

    plant = fmu_path(fmu_dir, "plant")
    if how == "backslash":
        broken = rewrite(plant, tmp_path / plant.name, add={"resources\\notes.txt": b"a Windows path"})
    else:
        broken = rewrite(plant, tmp_path / plant.name,
                         replace={"modelDescription.xml": lambda text: _break_plant(text, how)})
    fmpys = fmpy_validate_fmu(str(broken))
    assert (fmpys == []) == (how == "quoted name"), fmpys
    ours = [p for p in validate_fmu(broken).problems if p.startswith("modelDescription.xml: ")]
    assert ours == [f"modelDescription.xml: {p}" for p in fmpys]
    in_an_ssp = [p for p in _fmu_problems(broken.read_bytes())[0] if p.startswith("modelDescription.xml: ")]
    assert in_an_ssp == [f"modelDescription.xml: {p}" for p in fmpy_validate_fmu(io.BytesIO(broken.read_bytes()))]


def test_an_fmu_with_an_undefined_or_wrong_unit(fmu_dir, tmp_path, capsys):
    def change(text):
        return text.replace('unit="m/s2"', 'unit="furlong"', 1).replace('<BaseUnit rad="1"', '<BaseUnit m="1"', 1)

    broken = rewrite(fmu_path(fmu_dir, "plant"), tmp_path / "wmr_plant.fmu", replace={"modelDescription.xml": change})
    status, out, _ = run(capsys, broken)
    assert status == 1
    assert any("furlong" in line and "not defined" in line for line in out)
    assert f"{broken}: unit 'rad': BaseUnit {{'m': 1}} does not match its name ({{'rad': 1}})" in out


def test_a_file_that_is_no_zip(tmp_path, capsys):
    fake = tmp_path / "x.fmu"
    fake.write_text("hello")
    status, out, _ = run(capsys, fake)
    assert status == 1 and out[0].startswith(f"{fake}: not a zip archive, so not an FMU")


# -- the interpreter loader -------------------------------------------------------------------------


def test_loader_check_on_fake_fmus(fmu_dir, tmp_path, capsys):
    built = fmu_path(fmu_dir, "planner")
    complete = with_loader(built, tmp_path / "complete.fmu", config=LOADER)
    assert validate_fmu(complete).problems == []
    assert validate_fmu(built).problems == []  # build gives every FMU its loader
    no_loader = validate_fmu(with_loader(built, tmp_path / "no_loader.fmu", library=False)).problems
    assert no_loader == ["no interpreter loader (neither binaries/linux64/wmr_planner_pythonfmu.so nor "
                         f"{LOADER_CONFIG}): the FMU runs only in a host process that has already loaded libpython"]
    no_library = with_loader(built, tmp_path / "no_library.fmu", config=LOADER, library=False)
    assert validate_fmu(no_library).problems == [
        "interpreter loader: no binaries/linux64/wmr_planner_pythonfmu.so (pythonfmu's library, which the loader opens)"]
    no_config = with_loader(built, tmp_path / "no_config.fmu")
    assert validate_fmu(no_config).problems == [
        f"interpreter loader: no {LOADER_CONFIG} (where the loader finds libpython)"]
    for key in LOADER_KEYS:
        partial = with_loader(built, tmp_path / f"no_{key}.fmu", config={k: v for k, v in LOADER.items() if k != key})
        assert validate_fmu(partial).problems == [f"{LOADER_CONFIG}: no key '{key}'"]
    status, out, _ = run(capsys, complete, no_config)
    assert status == 1 and out[0].startswith(f"{complete}: OK (FMI 2.0 co-simulation FMU wmr_planner, 35 inputs")
    assert out[1:] == [f"{no_config}: interpreter loader: no {LOADER_CONFIG} (where the loader finds libpython)"]


def test_an_fmu_of_another_project_gets_only_the_generic_checks(fmu_dir, tmp_path):
    foreign = rewrite(fmu_path(fmu_dir, "planner"), tmp_path / "wmr_planner.fmu", drop=(FINGERPRINT_MEMBER,))
    assert validate_fmu(foreign).problems == []


def test_loader_problems_reads_the_config_only_when_there():
    names = {"binaries/linux64/m_pythonfmu.so", LOADER_CONFIG}
    assert loader_problems(names, "m", lambda member: b"{not json") [0].startswith(f"{LOADER_CONFIG}: not JSON")
    assert loader_problems(names, "m", lambda member: b"[]") == [f"{LOADER_CONFIG}: not a JSON object"]


# -- broken SSP archives ----------------------------------------------------------------------------


def broken_ssp(paper_ssp, tmp_path, ssd=None, **kwargs):
    replace = dict(kwargs.pop("replace", {}))
    if ssd is not None:
        replace["SystemStructure.ssd"] = ssd
    return rewrite(paper_ssp, tmp_path / "broken.ssp", replace=replace, **kwargs)


@pytest.mark.parametrize("change, expected", [
    pytest.param(lambda t: t.replace('startConnector="v_r" endElement="pifc_v" endConnector="r"',
                                     'startConnector="v_r" endElement="pifc_v" endConnector="q"'),
                 "connection planner.v_r -> pifc_v.q: component 'pifc_v' declares no connector 'q'", id="undeclared"),
    pytest.param(lambda t: t.replace('<ssd:Connector name="u1" kind="input">', '<ssd:Connector name="u9" kind="input">')
                 .replace('endConnector="u1"', 'endConnector="u9"'),
                 "component 'plant': connector 'u9' matches no variable of its FMU", id="missing-in-fmu"),
    pytest.param(lambda t: t.replace('<ssd:Connector name="x_r" kind="output">\n            <ssc:Real unit="m"/>',
                                     '<ssd:Connector name="x_r" kind="output">\n            <ssc:Integer/>'),
                 "component 'planner': connector 'x_r' is Integer but the FMU variable is Real", id="type"),
    pytest.param(lambda t: t.replace('startElement="plant" startConnector="x" endElement="planner" endConnector="x"',
                                     'startElement="plant" startConnector="theta" endElement="planner" endConnector="x"'),
                 "connection plant.theta -> planner.x: joins unit rad to unit m", id="unit"),
    pytest.param(lambda t: t.replace('startElement="plant" startConnector="x" endElement="planner" endConnector="x"',
                                     'startElement="planner" startConnector="x" endElement="plant" endConnector="x"'),
                 "connection planner.x -> plant.x: planner.x must be an output, it is an input", id="causality"),
    pytest.param(lambda t: t.replace('endElement="planner" endConnector="y"', 'endElement="planner" endConnector="x"'),
                 "connection plant.y -> planner.x: planner.x is already fed by plant.x", id="fed-twice"),
    pytest.param(lambda t: t.replace('startElement="disturbance"', 'startElement="wind"', 1),
                 "connection wind.d1 -> plant.d1: there is no component 'wind'", id="no-element"),
])
def test_a_broken_connection_is_named(paper_ssp, tmp_path, capsys, change, expected):
    broken = broken_ssp(paper_ssp, tmp_path, ssd=change)
    status, out, _ = run(capsys, broken)
    assert status == 1
    assert any(line.startswith(f"{broken}: SystemStructure.ssd line ") and line.endswith(expected) for line in out), out


def test_a_missing_source_is_named(paper_ssp, tmp_path, capsys):
    broken = broken_ssp(paper_ssp, tmp_path, drop=("resources/pifc_v.ssv", "resources/wmr_planner.fmu"))
    status, out, _ = run(capsys, broken)
    assert status == 1
    assert any(line.endswith("parameter binding of component 'pifc_v' refers to resources/pifc_v.ssv, which is not "
                             "in the archive") for line in out)
    assert any(line.endswith("component 'planner' refers to resources/wmr_planner.fmu, which is not in the archive")
               for line in out)


@pytest.mark.parametrize("change, expected", [
    pytest.param(lambda t: t.replace('<ssv:Integer value="0"/>', '<ssv:Real value="0.0"/>', 1),
                 "resources/pifc_v.ssv line 28: component 'pifc_v': parameter 'mode' is given as Real but the FMU "
                 "variable is Integer", id="type"),
    pytest.param(lambda t: t.replace('name="beta"', 'name="gamma"'),
                 "resources/pifc_v.ssv line 4: component 'pifc_v': parameter 'gamma' matches no variable of its FMU",
                 id="unknown"),
    pytest.param(lambda t: t.replace('name="beta"', 'name="u"'),
                 "resources/pifc_v.ssv line 4: component 'pifc_v': parameter 'u' sets an output, which a binding "
                 "cannot set", id="output"),
    pytest.param(lambda t: t.replace('"T_sigma">\n      <ssv:Real value="1.0"/>',
                                     '"T_sigma">\n      <ssv:Real value="1.0" unit="m"/>', 1),
                 "resources/pifc_v.ssv line 7: component 'pifc_v': parameter 'T_sigma' has unit m but the FMU "
                 "variable has unit s", id="unit"),
])
def test_a_broken_parameter_binding_is_named(paper_ssp, tmp_path, capsys, change, expected):
    broken = broken_ssp(paper_ssp, tmp_path, replace={"resources/pifc_v.ssv": change})
    status, out, _ = run(capsys, broken)
    assert status == 1 and f"{broken}: {expected}" in out, out


def test_bad_xml_and_schema_violations_are_named(paper_ssp, tmp_path, capsys):
    broken = broken_ssp(paper_ssp, tmp_path, ssd=lambda t: t.replace("</ssd:Connections>", "", 1))
    status, out, _ = run(capsys, broken)
    assert status == 1 and len(out) == 1
    assert out[0].startswith(f"{broken}: SystemStructure.ssd line ") and "not well-formed XML" in out[0]
    invalid = broken_ssp(paper_ssp, tmp_path, ssd=lambda t: t.replace("<ssd:Connections>", "<ssd:Wires/><ssd:Connections>"))
    status, out, _ = run(capsys, invalid)
    assert status == 1 and any("SystemStructure.ssd line" in line and "Wires" in line for line in out), out
    bad_ssv = broken_ssp(paper_ssp, tmp_path, replace={"resources/plant.ssv": lambda t: t.replace("<ssv:Parameters>", "")})
    status, out, _ = run(capsys, bad_ssv)
    assert status == 1 and any(line.startswith(f"{bad_ssv}: resources/plant.ssv line ") for line in out), out


def test_a_broken_fmu_inside_the_ssp_is_named_with_its_member(fmu_dir, paper_ssp, tmp_path, capsys):
    broken_fmu = rewrite(fmu_path(fmu_dir, "plant"), tmp_path / "wmr_plant.fmu", drop=("binaries/",))
    broken = broken_ssp(paper_ssp, tmp_path, drop=("resources/wmr_plant.fmu",),
                        add={"resources/wmr_plant.fmu": broken_fmu.read_bytes()})
    status, out, _ = run(capsys, broken)
    assert status == 1
    assert f"{broken}: resources/wmr_plant.fmu: no binary for linux64 (binaries/linux64/wmr_plant.so)" in out


# -- paths ------------------------------------------------------------------------------------------


def test_paths_that_are_no_artefacts_exit_2_with_one_line_each(tmp_path, fmu_dir, capsys):
    text = tmp_path / "notes.txt"
    text.write_text("")
    empty = tmp_path / "empty"
    empty.mkdir()
    status, out, err = run(capsys, tmp_path / "missing.fmu", text, empty, fmu_path(fmu_dir, "plant"))
    assert status == 2
    assert err == [f"wmr-cosim validate: error: {tmp_path / 'missing.fmu'}: no such file or folder",
                   f"wmr-cosim validate: error: {text}: not an FMU or SSP archive (the name must end in .fmu or .ssp)",
                   f"wmr-cosim validate: error: {empty}: the folder holds no .fmu or .ssp file"]
    assert len(out) == 1 and out[0].startswith(f"{fmu_path(fmu_dir, 'plant')}:")  # the good path is still checked


def test_command_line(fmu_dir, tmp_path, capsys):
    """In-process; the exit status through the process is tested on `run` (tests/test_cli_run.py)."""
    complete = with_loader(fmu_path(fmu_dir, "plant"), tmp_path / "wmr_plant.fmu", config=LOADER)
    assert main(["validate", str(complete)]) == 0
    r = capsys.readouterr()
    assert r.err == ""
    recorded = LOADER["libpython"]
    here = "present here" if Path(recorded).is_file() else "not on this machine"
    with zipfile.ZipFile(complete) as z:
        glibc = oldest_glibc([z.read("binaries/linux64/wmr_plant.so"), z.read("binaries/linux64/wmr_plant_pythonfmu.so")])
    assert r.out == (f"{complete}: OK (FMI 2.0 co-simulation FMU wmr_plant, 4 inputs, 6 outputs, 10 parameters; "
                     f"in a host without Python it loads $WMR_COSIM_LIBPYTHON, else {recorded} ({here}), "
                     f"else libpython3.11.so.1.0 from the dynamic linker's path; its binaries need glibc {glibc} or "
                     "newer)\n")


def test_command_line_refusal_and_help(tmp_path, capsys):
    status, out, err = run(capsys, tmp_path / "nothing.ssp")
    assert (status, out, len(err)) == (2, [], 1)
    with pytest.raises(SystemExit) as e:
        main(["validate", "--help"])
    assert e.value.code == 0 and "No FMU code runs" in capsys.readouterr().out


def test_an_fmu_whose_model_description_is_not_of_its_build(fmu_dir, tmp_path, capsys):
    """The GUID in modelDescription.xml against the one recorded at build (and held by the loader)."""
    fmu = fmu_path(fmu_dir, "pifc")
    with zipfile.ZipFile(fmu) as z:
        built = json.loads(z.read(FINGERPRINT_MEMBER))["guid"]
    other = "{00000000-0000-0000-0000-000000000000}"
    broken = rewrite(fmu, tmp_path / "wmr_pifc.fmu",
                     replace={"modelDescription.xml": lambda text: text.replace(built, other)})
    status, out, _ = run(capsys, broken)
    assert status == 1
    assert f"{broken}: modelDescription.xml declares GUID {other}, but the FMU was built with GUID {built}: " \
           "its binary refuses fmi2Instantiate" in out


# -- the interpreter a self-contained FMU carries ---------------------------------------------------

BUNDLE = "binaries/linux64/python"


def test_a_self_contained_fmu_says_so_with_the_glibc_its_binaries_need(fmu_dir, capsys):
    """The glibc is read from the symbol versions (loader/elf.py); readelf, where there, says the same."""
    import re
    import shutil
    import subprocess

    fmu = fmu_path(fmu_dir, "planner")
    status, out, _ = run(capsys, fmu)
    assert status == 0
    found = re.search(r"self-contained: it carries Python 3\.\d+ with the (\d+) modules its code imports, for hosts "
                      r"without Python; its binaries need glibc (\d+\.\d+) or newer\)$", out[0])
    assert found, out
    with zipfile.ZipFile(fmu) as z:
        manifest = json.loads(z.read(f"{BUNDLE}/wmr_python.json"))
        assert int(found[1]) == len(manifest["modules"]) and found[2] == manifest["glibc"]
        readelf = shutil.which("readelf")
        if readelf:
            versions = set()
            for name in z.namelist():
                if name.startswith("binaries/linux64/") and (name.endswith(".so") or ".so." in name):
                    path = Path(z.extract(name, fmu_dir.parent / "elf"))
                    text = subprocess.run([readelf, "-V", str(path)], capture_output=True, text=True).stdout
                    versions |= {tuple(map(int, v)) for v in re.findall(r"Name: GLIBC_(\d+)\.(\d+)\b", text)}
            assert found[2] == "{}.{}".format(*max(versions))


def test_a_module_the_code_imports_missing_from_the_interpreter_is_named(fmu_dir, tmp_path, capsys):
    """json: pythonfmu's slave imports it as it loads.  Taken out of the bytecode archive (and its manifest)."""
    fmu = fmu_path(fmu_dir, "pifc")
    with zipfile.ZipFile(fmu) as z:
        archive = z.read(f"{BUNDLE}/python311.zip")
        manifest = json.loads(z.read(f"{BUNDLE}/wmr_python.json"))
    inner = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(archive)) as old, zipfile.ZipFile(inner, "w") as new:
        for name in old.namelist():
            if not name.startswith("json/"):
                new.writestr(name, old.read(name))
    manifest["modules"] = [m for m in manifest["modules"] if m != "json" and not m.startswith("json.")]
    broken = rewrite(fmu, tmp_path / "wmr_pifc.fmu", drop=(f"{BUNDLE}/python311.zip", f"{BUNDLE}/wmr_python.json"),
                     add={f"{BUNDLE}/python311.zip": inner.getvalue(),
                          f"{BUNDLE}/wmr_python.json": json.dumps(manifest).encode()})
    status, out, _ = run(capsys, broken)
    assert status == 1
    assert f"{broken}: its code imports json, which the interpreter it carries does not hold" in out, out


def test_a_module_in_the_manifest_but_not_in_the_fmu_and_a_missing_libpython_are_named(fmu_dir, tmp_path, capsys):
    fmu = fmu_path(fmu_dir, "pifc")
    broken = rewrite(fmu, tmp_path / "wmr_pifc.fmu",
                     drop=(f"{BUNDLE}/libpython3.11.so.1.0", f"{BUNDLE}/lib-dynload/math.cpython-311-x86_64-linux-gnu.so"))
    status, out, _ = run(capsys, broken)
    assert status == 1
    assert f"{broken}: the interpreter it carries: no {BUNDLE}/libpython3.11.so.1.0" in out, out
    assert f"{broken}: the interpreter it carries: module math is in its manifest but not in it" in out, out


def test_a_binary_cut_short_is_named(fmu_dir, tmp_path, capsys):
    """A host that loads it dies of a SIGBUS (its pages past the end): validate says so, and run refuses it."""
    fmu = fmu_path(fmu_dir, "pifc")
    with zipfile.ZipFile(fmu) as z:
        loader_bytes = z.read("binaries/linux64/wmr_pifc.so")
    broken = rewrite(fmu, tmp_path / "wmr_pifc.fmu", drop=("binaries/linux64/wmr_pifc.so",),
                     add={"binaries/linux64/wmr_pifc.so": loader_bytes[:1000]})
    status, out, _ = run(capsys, broken)
    assert status == 1
    assert any(line.startswith(f"{broken}: binaries/linux64/wmr_pifc.so is 1000 bytes where its segments") for line in out), out


@pytest.mark.parametrize("member, data, said", [
    ("../outside.txt", b"x", "member '../outside.txt' has an absolute path or a '..' component"),
    ("/etc/absolute.txt", b"x", "member '/etc/absolute.txt' has an absolute path or a '..' component"),
    ("modelDescription.xml", None, "member 'modelDescription.xml' appears twice"),
])
def test_validate_refuses_an_fmu_that_run_refuses_to_unpack(fmu_dir, tmp_path, capsys, member, data, said):
    import warnings

    fmu = fmu_path(fmu_dir, "plant")
    broken = tmp_path / "wmr_plant.fmu"
    broken.write_bytes(fmu.read_bytes())
    with zipfile.ZipFile(broken, "a") as z, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # zipfile warns of a name twice: the point here
        z.writestr(member, data if data is not None else z.read(member))
    status, out, _ = run(capsys, broken)
    assert status == 1 and out == [f"{broken}: {said}; refusing the archive" if "twice" in said
                                   else f"{broken}: {said}; refusing to unpack the archive"], out


def test_validate_refuses_an_ssp_with_its_system_structure_twice(paper_ssp, tmp_path, capsys):
    import warnings

    broken = tmp_path / "paper_case.ssp"
    broken.write_bytes(paper_ssp.read_bytes())
    with zipfile.ZipFile(broken, "a") as z, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        z.writestr("SystemStructure.ssd", z.read("SystemStructure.ssd"))
    status, out, _ = run(capsys, broken)
    assert status == 1 and out == [f"{broken}: member 'SystemStructure.ssd' appears twice; refusing the archive"], out
