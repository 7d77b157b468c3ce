"""The GUID: an FMU runs only with its own model description.

FMI 2.0 (section 2.1.5) has the host pass the ``guid`` of modelDescription.xml to
``fmi2Instantiate``, which "must be identical to the one stored inside the fmi2Instantiate
function" and "cannot be null".  pythonfmu's library ignores it (and pythonfmu draws a new
GUID at every build, which the builder replaces with one named by the content), so the builder records the model description's GUID in the FMU's
build record and compiles it into the loader, which refuses any other one, NULL and "" too.
The orchestrator compares the two before anything runs.
"""

import re
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from ctypes import byref
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import fmi2CoSimulation

from conftest import FMU2TrackedSlave

from test_c_host import Unpacked, c_host, run_host  # noqa: F401 (c_host is a fixture)
from test_faults import assert_refused, in_fmu, out, paper_ssp, rewrite_zip  # noqa: F401 (fixtures)
from wmr_cosim.components import loader
from wmr_cosim.components.build import COMPONENTS, FINGERPRINT_MEMBER, build_record, fmu_path
from wmr_cosim.orchestrator.slave import extracted_fmu

OTHER = "00000000-1111-2222-3333-444444444444"
PIFC = "resources/wmr_pifc.fmu"

needs_loader = pytest.mark.skipif(loader.loader_plan().problem is not None,
                                  reason="no loader can be built here: the binary is pythonfmu's, which ignores GUIDs")


@pytest.mark.parametrize("name", COMPONENTS)
def test_the_build_record_holds_the_model_descriptions_guid(fmu_dir, name):
    fmu = fmu_path(fmu_dir, name)
    guid = read_model_description(str(fmu)).guid
    assert re.fullmatch(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}", guid)
    assert build_record(fmu)["guid"] == guid


def _instantiate(host, fmu, guid):
    """fmi2Instantiate of ``fmu`` given ``guid`` (None: NULL) with the host's logger: the component or None."""
    md = read_model_description(str(fmu))
    slave = FMU2TrackedSlave(guid=md.guid, unzipDirectory=extracted_fmu(fmu),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="mismatched")
    uri = Path(slave.unzipDirectory, "resources").as_uri().encode()
    component = slave.fmi2Instantiate(b"mismatched", fmi2CoSimulation, None if guid is None else guid.encode(), uri,
                                      byref(host.callbacks), False, False)
    if component:
        slave.component = component
        host._slaves.append(slave)  # freed with the host
    return component


@needs_loader
@pytest.mark.parametrize("given, words", [
    (OTHER, [f"GUID {OTHER} does not match this FMU's GUID"]),
    ("", ["the host passed no GUID (an empty string)", "FMI 2.0 requires"]),
    (None, ["the host passed no GUID (NULL)", "FMI 2.0 requires"]),
])
def test_the_loader_refuses_another_guid_with_both_in_its_message(fmu_dir, host, given, words):
    fmu = fmu_path(fmu_dir, "plant")
    own = read_model_description(str(fmu)).guid
    assert _instantiate(host, fmu, given) is None
    refusals = [(status, text) for name, status, text in host.messages if name == "mismatched"]
    assert len(refusals) == 1, host.messages
    status, text = refusals[0]
    assert status == 3  # fmi2Error
    assert text.startswith("wmr_plant: fmi2Instantiate: ") and own in text, text
    for w in words:
        assert w in text, text
    assert _instantiate(host, fmu, own)  # and its own is accepted


@needs_loader
def test_the_c_host_with_another_guid_is_refused(c_host, fmu_dir, tmp_path):  # noqa: F811
    plant = Unpacked(fmu_path(fmu_dir, "plant"), tmp_path / "plant")
    own = plant.md.guid
    plant.md.guid = OTHER
    done = run_host(c_host, plant, 0.1, 2, ("x",))
    assert done.returncode == 2 and "fmi2Instantiate failed" in done.stderr, done.stderr
    line = next(line for line in done.stderr.splitlines() if "fmi2Instantiate:" in line)
    assert line.startswith("[host 3 logStatusError] wmr_plant: fmi2Instantiate: GUID ")
    assert OTHER in line and own in line
    # ... and nothing of Python was loaded for it: the check comes first (no interpreter message)
    assert "Python" not in done.stderr


def _with_guid(guid, record_too):
    """An SSP edit of the PIFC FMU: its model description declares ``guid`` (and its build record, if told)."""
    def edit(info, data, _):
        if info.filename == "modelDescription.xml":
            root = ET.fromstring(data)
            old = root.get("guid")
            data = data.replace(f'guid="{old}"'.encode(), f'guid="{guid}"'.encode())
            assert ET.fromstring(data).get("guid") == guid
        elif info.filename == FINGERPRINT_MEMBER and record_too:
            data = re.sub(rb'"guid": "[^"]*"', f'"guid": "{guid}"'.encode(), data)
        return info, data
    return in_fmu(PIFC, edit)


def _pifc_guid(fmu_dir):
    return read_model_description(str(fmu_path(fmu_dir, "pifc"))).guid


def test_a_model_description_of_another_build_is_a_user_error(paper_ssp, fmu_dir, tmp_path, out, capsys):  # noqa: F811
    ssp = rewrite_zip(paper_ssp, tmp_path / "bad.ssp", _with_guid(OTHER, record_too=False))
    line = assert_refused(capsys, out, ["run", ssp, "--out", out, "--stop-time", 1, "--no-plots"], 2,
                          "pifc_v: resources/wmr_pifc.fmu", OTHER, _pifc_guid(fmu_dir), "built with")
    assert "not the FMU's own" in line


@needs_loader
def test_the_loaders_refusal_reaches_the_user_as_one_line(paper_ssp, fmu_dir, tmp_path):  # noqa: F811
    """The build record altered too: only the binary knows; the run stops at fmi2Instantiate, exit 2.
    In a process of its own: the altered FMU's library stays loaded in the process that ran it."""
    ssp = rewrite_zip(paper_ssp, tmp_path / "bad.ssp", _with_guid(OTHER, record_too=True))
    with zipfile.ZipFile(ssp) as z:
        assert OTHER.encode() in z.read(PIFC)
    done = subprocess.run([sys.executable, "-m", "wmr_cosim", "run", str(ssp), "--out", str(tmp_path / "o"),
                           "--stop-time", "1", "--no-plots"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    for culprit in ("pifc_v: wmr_pifc.fmu cannot be instantiated", f"GUID {OTHER} does not match this FMU's GUID",
                    _pifc_guid(fmu_dir)):
        assert culprit in done.stderr, done.stderr
    assert not (tmp_path / "o" / "results.csv").exists()
