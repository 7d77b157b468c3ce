"""The interpreter a self-contained FMU carries (wmr_cosim/components/loader/bundle.py), on a machine that has
Python too: what it holds, that the host's Python environment does not reach it, that it writes no bytecode,
and that WMR_COSIM_LIBPYTHON still chooses the interpreter.  With no Python on the machine at all:
tests/test_without_python.py."""

import json
import os
import zipfile
from pathlib import Path

import pytest

from test_c_host import CLEAN_ENV, c_host, run_host, table, unpack  # noqa: F401 (fixtures)
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.loader import bundle

BUNDLE = "binaries/linux64/python"


def test_the_fmu_carries_cpythons_license_and_those_of_the_libraries_it_holds(fmu_dir):
    with zipfile.ZipFile(fmu_path(fmu_dir, "pifc")) as z:
        names = set(z.namelist())
        assert "PYTHON SOFTWARE FOUNDATION LICENSE" in z.read("documentation/licenses/CPython.txt").decode()
        manifest = json.loads(z.read(f"{BUNDLE}/wmr_python.json"))
    for library in manifest["preload"]:  # libuuid: its Debian copyright file
        assert f"documentation/licenses/{library.split('/')[-1].split('.so')[0]}.txt" in names


def test_the_bundle_holds_the_recorded_modules_and_nothing_of_the_fmus_own_code(fmu_dir):
    with zipfile.ZipFile(fmu_path(fmu_dir, "plant")) as z:
        manifest = json.loads(z.read(f"{BUNDLE}/wmr_python.json"))
        inner = zipfile.ZipFile(__import__("io").BytesIO(z.read(f"{BUNDLE}/{bundle.module_path()[0]}"))).namelist()
    assert "encodings/utf_8.pyc" in inner and "json/__init__.pyc" in inner  # startup, and pythonfmu's slave
    assert not any(name.startswith(("_wmr_", "pythonfmu", "wmr_cosim")) for name in inner)
    assert "_hashlib" not in manifest["modules"] and "_sha256" in manifest["modules"]  # no OpenSSL
    assert all(name.endswith(".pyc") for name in inner)  # nothing to compile where the FMU runs
    assert "ctypes" not in manifest["modules"]  # FMI 2.0: pythonfmu does not import it


def test_the_hosts_python_environment_does_not_reach_it_and_it_writes_no_bytecode(c_host, unpack, tmp_path):
    """PYTHONPATH with a module that shadows json and fails, a PYTHONHOME that is no Python, a working
    directory of its own: the C host's run is the same as with a clean environment, and nothing is written."""
    poison = tmp_path / "poison"
    poison.mkdir()
    (poison / "json.py").write_text("raise ImportError('the host environment reached the FMU')\n")
    (poison / "math.py").write_text("raise ImportError('the host environment reached the FMU')\n")
    pifc = unpack("pifc")
    before = {p for p in pifc.dir.rglob("*")}
    env = {**CLEAN_ENV, "PYTHONPATH": str(poison), "PYTHONHOME": str(tmp_path / "nowhere"), "PYTHONSTARTUP": "x"}
    work = tmp_path / "work"
    work.mkdir()
    ramps = {"r": (0.02, 0.0), "y": (0.0, 0.0002)}
    poisoned = run_host(c_host, pifc, 0.1, 50, ("u", "r_f", "e"), ramps=ramps, env=env, cwd=work)
    clean = run_host(c_host, pifc, 0.1, 50, ("u", "r_f", "e"), ramps=ramps)
    assert (table(poisoned) == table(clean)).all()
    assert {p for p in pifc.dir.rglob("*")} == before and list(work.iterdir()) == []  # no __pycache__ anywhere


def test_wmr_cosim_libpython_naming_a_library_that_does_not_load_is_one_line(c_host, unpack, tmp_path):
    pifc = unpack("pifc")
    missing = tmp_path / "libpython3.11.so.1.0"
    done = run_host(c_host, pifc, 0.1, 1, ("u",), env={**CLEAN_ENV, "WMR_COSIM_LIBPYTHON": str(missing)})
    assert done.returncode == 2
    lines = [line for line in done.stderr.splitlines() if "logStatusFatal" in line]
    assert len(lines) == 1 and f"WMR_COSIM_LIBPYTHON names a libpython that does not load: {missing}" in lines[0]


def test_wmr_cosim_libpython_runs_the_fmu_on_the_named_interpreter(c_host, unpack):
    """The machine's libpython, named, is the one the dynamic linker loads (LD_DEBUG=files), not the FMU's;
    the run is the same (the same code on the same Python version)."""
    from wmr_cosim.components.loader import loader_plan

    pifc = unpack("pifc")
    ramps = {"r": (0.02, 0.0), "y": (0.0, 0.0002)}
    machine = loader_plan().libpython
    named = run_host(c_host, pifc, 0.1, 30, ("u",), ramps=ramps,
                     env={**CLEAN_ENV, "WMR_COSIM_LIBPYTHON": machine, "LD_DEBUG": "files"})
    own = run_host(c_host, pifc, 0.1, 30, ("u",), ramps=ramps, env={**CLEAN_ENV, "LD_DEBUG": "files"})
    carried = f"{BUNDLE}/libpython"
    assert f"file={machine}" in named.stderr and carried not in named.stderr
    assert carried in own.stderr and f"file={machine}" not in own.stderr
    assert (table(named) == table(own)).all()


def test_the_loader_itself_asks_for_glibc_2_7_at_most(fmu_dir, fmu3_dir):
    """So that on an older glibc than the interpreter's it loads and says what is missing
    (tests/test_without_python.py); pythonfmu's library and the interpreter ask for more."""
    from wmr_cosim.components.loader.elf import glibc_versions, needed

    for fmu, folder in ((fmu_path(fmu_dir, "plant"), "linux64"), (fmu_path(fmu3_dir, "plant"), "x86_64-linux")):
        with zipfile.ZipFile(fmu) as z:
            data = z.read(f"binaries/{folder}/wmr_plant.so")
        assert max(glibc_versions(data)) <= (2, 7)
        assert {"libdl.so.2", "libpthread.so.0"} <= set(needed(data))  # where glibc before 2.34 keeps dlopen


def _other_python():
    """An interpreter of another minor version than this one, with a shared library, or None."""
    import glob
    import shutil
    import subprocess
    import sys

    ours = f"{sys.version_info[0]}.{sys.version_info[1]}"
    found = [shutil.which(f"python3.{minor}") for minor in range(10, 15)]
    found += sorted(glob.glob(os.path.expanduser("~/.pyenv/versions/3.*/bin/python3.*[0-9]")))
    for python in filter(None, found):
        done = subprocess.run([python, "-c", "import sys, sysconfig; print(f'{sys.version_info[0]}.{sys.version_info[1]}',"
                               " sysconfig.get_config_var('Py_ENABLE_SHARED'))"], capture_output=True, text=True)
        version, _, shared = done.stdout.strip().partition(" ")
        if done.returncode == 0 and version != ours and version >= "3.10" and shared == "1":
            return python, version
    return None


@pytest.mark.parametrize("host_python", ["this", "another"])
def test_in_a_python_host_the_fmu_runs_on_its_interpreter_and_adds_its_bundle_only_for_its_version(unpack, host_python):
    """The rule of two Python versions in one process (the README): the FMU's code runs on the interpreter the
    process has; the bundle's modules join it, after the host's own, only where it is of the bundle's version."""
    import subprocess
    import sys

    if host_python == "this":
        python, version = sys.executable, f"{sys.version_info[0]}.{sys.version_info[1]}"
    else:
        other = _other_python()
        if other is None:
            pytest.skip("no Python of another minor version (3.10 and newer, with its shared library) on this machine")
        python, version = other
    pifc = unpack("pifc")
    done = subprocess.run([python, str(Path(__file__).parent / "ctypes_host.py"), str(pifc.dir), "wmr_pifc"],
                          capture_output=True, text=True, timeout=120, env={**CLEAN_ENV, "PYTHONNOUSERSITE": "1"})
    assert done.returncode == 0, done.stderr
    ran = json.loads(done.stdout.splitlines()[-1])
    assert ran["statuses"] == [0, 0, 0, 0] and ran["version"] == [int(v) for v in version.split(".")]
    if host_python == "this":  # the bundle's two entries, after every entry of the host's
        assert [Path(p).name for p in ran["bundle_entries"]] == bundle.module_path()
        assert ran["path"][-2:] == ran["bundle_entries"]
    else:
        assert ran["bundle_entries"] == []


def test_a_cut_libpython_named_by_wmr_cosim_libpython_is_one_line_not_a_sigbus(c_host, unpack, tmp_path):
    from wmr_cosim.components.loader import loader_plan

    cut = tmp_path / "libpython3.11.so.1.0"
    cut.write_bytes(Path(loader_plan().libpython).read_bytes()[:1000])
    pifc = unpack("pifc")
    done = run_host(c_host, pifc, 0.1, 1, ("u",), env={**CLEAN_ENV, "WMR_COSIM_LIBPYTHON": str(cut)})
    assert done.returncode == 2  # refused, no signal
    lines = [line for line in done.stderr.splitlines() if "logStatusFatal" in line]
    assert len(lines) == 1 and f"{cut} (cut short: 1000 bytes where it needs" in lines[0], done.stderr


def test_a_cut_carried_library_is_not_loaded_and_the_machines_python_serves(c_host, unpack):
    """The carried libpython's libraries (libuuid here) cut short: never mapped (a SIGBUS), the FMU runs on the
    machine's Python where there is one (tests/test_without_python.py: one log line where there is none)."""
    from wmr_cosim.components.loader import loader_plan

    pifc = unpack("pifc")
    library = pifc.dir / "binaries" / "linux64" / "python" / "lib" / "libuuid.so.1"
    library.write_bytes(library.read_bytes()[:1000])
    done = run_host(c_host, pifc, 0.1, 1, ("u",), env={**CLEAN_ENV, "LD_DEBUG": "files"})
    assert done.returncode == 0, done.stderr
    assert f"file={library}" not in done.stderr and f"file={loader_plan().libpython}" in done.stderr
