"""Folders of any name: UTF-8, spaces, '%', '#', '?', tabs, and relative cache paths, in every host.

FMI 2.0 hands an FMU its resources as a file URI, which fmpy percent-encodes (``Path.as_uri()``)
and pythonfmu took for a path: the loader decodes it (``resource_folder`` in fmi2_loader.c).
FMI 3.0 hands a path.
"""

import ctypes
import os
import subprocess
import sys
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CoSimulation, fmi2False
from fmpy.fmi3 import FMU3Slave

from test_c_host import CLEAN_ENV, Unpacked, c_host, run_host, table  # noqa: F401 (c_host is a fixture)
from wmr_cosim.components.build import fmu_path

NAMES = ["a b", "jösé", "100%41", "hash#tag", "what?", "tab\there", "ü %20#?\t all"]


def unpacked(fmu, where):
    with zipfile.ZipFile(fmu) as z:
        z.extractall(where)
    return where


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_runs_the_fmi2_fmu_in_a_folder_of_any_name(fmu_dir, tmp_path, name):
    folder = unpacked(fmu_path(fmu_dir, "pifc"), tmp_path / name)
    md = read_model_description(str(folder / "modelDescription.xml"))
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="wmr_pifc", instanceName="odd")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s.setReal([vr["r"], vr["y"]], [1.0, 0.0])
    s.doStep(0.0, 0.1)
    assert s.getReal([vr["u"]])[0] > 0  # the controller ran: its code was found in the resources
    s.terminate()
    s.freeInstance()


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_runs_the_fmi3_fmu_in_a_folder_of_any_name(fmu3_dir, tmp_path, name):
    folder = unpacked(fmu_path(fmu3_dir, "pifc"), tmp_path / name)
    md = read_model_description(str(folder / "modelDescription.xml"))
    s = FMU3Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="wmr_pifc", instanceName="odd")
    s.instantiate()
    s.enterInitializationMode()
    s.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s.setFloat64([vr["r"], vr["y"]], [1.0, 0.0])
    s.doStep(0.0, 0.1)
    assert s.getFloat64([vr["u"]])[0] > 0
    s.terminate()
    s.freeInstance()


@pytest.mark.parametrize("name", NAMES)
def test_the_c_host_runs_the_fmu_in_a_folder_of_any_name(c_host, fmu_dir, tmp_path, name):
    """The C host passes file://<path> as it is, not percent-encoded, as many hosts do."""
    fmu = Unpacked(fmu_path(fmu_dir, "pifc"), tmp_path / name)
    rows = table(run_host(c_host, fmu, 0.1, 5, ("u",), ramps={"r": (1.0, 0.0)}))
    assert rows[-1, 1] > 0


def test_a_resource_location_that_is_no_file_uri_is_refused_with_a_log_line(fmu_dir, tmp_path, host):
    folder = unpacked(fmu_path(fmu_dir, "pifc"), tmp_path / "fmu")
    md = read_model_description(str(folder / "modelDescription.xml"))
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="wmr_pifc", instanceName="bad uri")
    # (the loader doubles a '%' for hosts that take its messages as formats)
    for location, said in ((b"http://example.invalid/resources", "the resource location http://example.invalid"),
                           (b"file://otherhost/resources", "the resource location file://otherhost/resources"),
                           (b"relative/resources", "the resource location relative/resources"),
                           (b"file:///bad%zzescape", "the resource location file:///bad%%zzescape"),
                           (f"file://{folder}/nowhere".encode(), f"the resources folder {folder}/nowhere does not")):
        component = s.fmi2Instantiate(b"bad uri", fmi2CoSimulation, md.guid.encode(), location,
                                      ctypes.byref(host.callbacks), fmi2False, fmi2False)
        assert not component
        assert said in host.text(), host.text()


@pytest.mark.parametrize("cache", [NAMES[-1], "relative cache"])
def test_wmr_cosim_run_takes_a_cache_of_any_name(paper_ssp, tmp_path, cache):
    """The default cache of a user whose home is /home/jösé, or WMR_COSIM_CACHE relative to the working folder."""
    where = str(tmp_path / cache) if cache != "relative cache" else "relative cache/ü"
    done = subprocess.run([sys.executable, "-m", "wmr_cosim", "run", str(paper_ssp), "--out", str(tmp_path / "out"),
                           "--stop-time", "2", "--no-plots", "--quiet"], capture_output=True, text=True, cwd=tmp_path,
                          env={**os.environ, "WMR_COSIM_CACHE": where}, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "results.csv").is_file()
    assert any((tmp_path / cache.split("/")[0]).rglob("modelDescription.xml"))  # the FMUs unpacked there
