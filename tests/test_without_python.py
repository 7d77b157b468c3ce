"""The FMUs on a machine with no Python at all: a chroot holding only a host, its C and C++ runtime and
the unpacked FMUs.

Every FMU of ``wmr-cosim build`` carries its interpreter (``wmr_cosim/components/loader/bundle.py``);
here nothing of Python is anywhere else.  The hosts: the small C hosts (FMI 2.0 and FMI 3.0), fmusim,
and OMSimulator's command line coupling the paper case.  A chroot needs root (CI runs as root);
without it these tests skip and say so.
"""

import math
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
from fmpy import read_model_description, simulate_fmu

from closed_forms import lag_integrator_step
from conftest import get, set_
from foreign_hosts import largest_difference, program, read_csv
from test_c_host import compile_host
from test_omsimulator import TOLERANCE, as_elements, jacobi
from wmr_cosim.components.build import fmu_path
from wmr_cosim.components.registry import COMPONENTS

HOSTS = Path(__file__).parent / "c_host"
CHROOT = shutil.which("chroot") or "/usr/sbin/chroot"


def _closure(binary):
    """Every shared library ``binary`` loads (ldd), by absolute path."""
    files = set()
    out = subprocess.run(["ldd", str(binary)], capture_output=True, text=True).stdout
    for line in out.splitlines():
        parts = line.split()
        for part in parts:
            if part.startswith("/") and Path(part).exists():
                files.add(Path(part))
    return files


def _install(root, path, at=None):
    target = root / (at or str(path).lstrip("/"))
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(os.path.realpath(path), target)
    return target


@pytest.fixture(scope="module")
def machine(tmp_path_factory, fmu_dir, fmu3_dir):
    """A root folder for chroot: the C runtime (as the C hosts link it, libstdc++ and libgcc_s for pythonfmu's
    library), the hosts, and every FMU unpacked in /fmus/<fmi>/<model>."""
    if os.geteuid() != 0 or not os.path.exists(CHROOT):
        pytest.skip("a chroot needs root and chroot(8): run as root (CI does)")
    root = tmp_path_factory.mktemp("no_python")
    build = tmp_path_factory.mktemp("hosts")
    hosts = {"fmi2_host": compile_host(HOSTS / "fmi2_host.c", build / "fmi2_host"),
             "fmi3_host": compile_host(HOSTS / "fmi3_host.c", build / "fmi3_host")}
    runtime = set()
    known = subprocess.run(["/sbin/ldconfig", "-p"], capture_output=True, text=True).stdout
    # the C and C++ runtime (libdl and libpthread: glibc's, named by the loader for glibc older than 2.34)
    for name in ("libc.so.6", "libm.so.6", "libdl.so.2", "libpthread.so.0", "libstdc++.so.6", "libgcc_s.so.1"):
        runtime |= {Path(line.split(" => ")[1]) for line in known.splitlines()
                    if line.strip().startswith(name + " ") and "x86-64" in line}
    for name, binary in hosts.items():
        _install(root, binary, f"bin/{name}")
        runtime |= _closure(binary)
    for path in runtime:
        _install(root, path)
    (root / "tmp").mkdir()
    for fmi, folder in ((2, fmu_dir), (3, fmu3_dir)):
        for name in COMPONENTS:
            with zipfile.ZipFile(fmu_path(folder, name)) as z:
                z.extractall(root / "fmus" / str(fmi) / COMPONENTS[name].model_name)
    return root


def add_program(root, name):
    """A host program of ../shared/hosts installed into the chroot with what it links."""
    binary = program(name)
    for path in _closure(binary):
        _install(root, path)
    return "/" + str(_install(root, binary, f"bin/{binary.name}").relative_to(root))


def no_python_outside_the_fmus(root):
    """Nothing named python anywhere but in the FMUs: /fmus, and /tmp (the archives the hosts unpack there)."""
    found = [p for p in root.rglob("*") if "python" in p.name.lower() and p.relative_to(root).parts[0] not in
             ("fmus", "tmp")]
    assert found == [], found


def in_chroot(root, *args, timeout=300, proc=False):
    """``args`` run in the chroot ``root``; ``proc``: with /proc mounted there, in a mount namespace of the
    run's own (gone with it), for hosts that find their files through /proc/self/exe (OMSimulator)."""
    command = [CHROOT, str(root), *map(str, args)]
    if proc:
        unshare = shutil.which("unshare")
        if unshare is None:
            pytest.skip("no unshare(1) (Debian: util-linux) to mount /proc in a namespace of the run's own")
        (root / "proc").mkdir(exist_ok=True)
        command = [unshare, "--mount", "--fork", "sh", "-c", 'mount -t proc proc "$0/proc" && exec "$@"', str(root),
                   *command]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout,
                          env={"PATH": "/bin:/usr/bin:/sbin:/usr/sbin", "LANG": "C", "HOME": "/tmp"})


def rows(done):
    assert done.returncode == 0, done.stderr[-3000:]
    return np.array([[float(x) for x in line.split(",")] for line in done.stdout.split()])


def fmu_args(root, fmi, name):
    model = COMPONENTS[name].model_name
    md = read_model_description(str(root / "fmus" / str(fmi) / model / "modelDescription.xml"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    token = md.guid if fmi == 2 else md.instantiationToken
    return f"/fmus/{fmi}/{model}", model, token, vr


def test_the_chroot_holds_nothing_of_python_but_the_fmus(machine):
    no_python_outside_the_fmus(machine)
    carried = sorted(p.relative_to(machine).as_posix() for p in machine.rglob("libpython*"))
    assert carried and all(p.startswith("fmus/") for p in carried)  # one in each FMU, none elsewhere


@pytest.mark.parametrize("fmi", (2, 3))
def test_the_plant_equals_its_closed_form_with_no_python_on_the_machine(machine, fmi):
    where, model, token, vr = fmu_args(machine, fmi, "plant")
    u1, u2, x0, y0, th0 = 0.05, 0.02, 1.0, -2.0, 0.3
    done = in_chroot(machine, f"/bin/fmi{fmi}_host", where, model, token, "0.1", "100",
                     "-r", f"{vr['x0']}={x0}", "-r", f"{vr['y0']}={y0}", "-r", f"{vr['theta0']}={th0}",
                     "-t", f"{vr['u1']}={u1},0", "-t", f"{vr['u2']}={u2},0",
                     "-o", ",".join(str(vr[n]) for n in ("x", "y", "theta", "v")))
    table = rows(done)
    k1, T1, k2, T2 = (COMPONENTS["plant"].defaults()[n] for n in ("k_p1", "T_sigma1", "k_p2", "T_sigma2"))
    for t, x, y, th, v in table[[40, -1]]:
        assert v == pytest.approx(lag_integrator_step(t, k1, u1, T1), rel=1e-12, abs=1e-14)
        assert th == pytest.approx(th0 + lag_integrator_step(t, k2, u2, T2), rel=1e-12, abs=1e-14)

        def speed(s):
            return lag_integrator_step(s, k1, u1, T1)

        def heading(s):
            return th0 + lag_integrator_step(s, k2, u2, T2)

        assert x == pytest.approx(x0 + scipy.integrate.quad(lambda s: speed(s) * math.cos(heading(s)), 0, t,
                                                            epsabs=1e-13)[0], abs=1e-9)
        assert y == pytest.approx(y0 + scipy.integrate.quad(lambda s: speed(s) * math.sin(heading(s)), 0, t,
                                                            epsabs=1e-13)[0], abs=1e-9)


@pytest.mark.parametrize("fmi", (2, 3))
def test_the_pifc_with_no_python_on_the_machine_equals_the_same_fmu_under_fmpy(machine, fmu_dir, fmu3_dir, host,
                                                                               fmi):
    where, model, token, vr = fmu_args(machine, fmi, "pifc")
    steps = 300
    done = in_chroot(machine, f"/bin/fmi{fmi}_host", where, model, token, "0.1", str(steps),
                     "-t", f"{vr['r']}=0.02,0", "-t", f"{vr['y']}=0,0.0002", "-o", f"{vr['u']},{vr['r_f']},{vr['e']}")
    table = rows(done)[-steps:]  # the FMI 3.0 host prints the row after initialization first
    fmu = fmu_path(fmu_dir if fmi == 2 else fmu3_dir, "pifc")
    if fmi == 2:
        s = host.instantiate(fmu, "pifc under fmpy")
        expected = []
        for k in range(steps):
            set_(s, r=0.02, y=0.0002 * (k * 0.1))
            s.doStep(k * 0.1, 0.1)
            expected.append(get(s, "u", "r_f", "e"))
    else:
        inputs = np.array([(k * 0.1, 0.02, 0.0002 * (k * 0.1)) for k in range(steps + 1)],
                          dtype=[("time", float), ("r", float), ("y", float)])
        result = simulate_fmu(str(fmu), stop_time=steps * 0.1, output_interval=0.1, input=inputs,
                              output=["u", "r_f", "e"])
        expected = [tuple(r)[1:] for r in result[1:]]
    np.testing.assert_array_equal(table[:, 1:], np.array(expected, dtype=float))
    assert np.ptp(table[:, 1]) > 0.01


@pytest.mark.parametrize("fmi, name", [(fmi, name) for fmi in (2, 3) for name in COMPONENTS])
def test_fmusim_runs_every_fmu_with_no_python_on_the_machine_as_fmpy_does(machine, fmu_dir, fmu3_dir, fmi, name):
    fmusim = add_program(machine, "fmusim")
    no_python_outside_the_fmus(machine)
    where, model, _, _ = fmu_args(machine, fmi, name)
    archive = machine / "tmp" / f"{model}_{fmi}.fmu"
    shutil.copyfile(fmu_path(fmu_dir if fmi == 2 else fmu3_dir, name), archive)
    done = in_chroot(machine, fmusim, "--output-file", f"/tmp/{model}_{fmi}.csv", f"/tmp/{archive.name}")
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    got = read_csv(machine / "tmp" / f"{model}_{fmi}.csv")
    experiment = read_model_description(str(archive)).defaultExperiment
    expected = simulate_fmu(str(archive), output_interval=float(experiment.stepSize))  # this process's Python
    reference = (list(expected.dtype.names), {round(float(r[0]), 6): [float(x) for x in r] for r in expected})
    difference, time, column, times = largest_difference(got, reference)
    assert times == len(reference[1]) and difference <= 1e-12 * max(1.0, time), (column, time)


def test_omsimulator_couples_the_paper_case_with_no_python_on_the_machine_as_our_jacobi_master(machine, fmu_dir):
    """Four FMUs (five instances) in one process without Python share the interpreter the first one starts."""
    oms = add_program(machine, "OMSimulator")
    no_python_outside_the_fmus(machine)
    shutil.copyfile(fmu_dir / "paper_case.ssp", machine / "tmp" / "paper_case.ssp")
    stop = 100.0
    done = in_chroot(machine, oms, f"--stopTime={stop}", "--resultFile=/tmp/oms.csv", "--tempDir=/tmp",
                     "/tmp/paper_case.ssp", proc=True)
    assert done.returncode == 0 and "error:" not in done.stdout, done.stdout[-3000:] + done.stderr[-2000:]
    expected = jacobi(fmu_dir / "paper_case.ssp", stop)
    difference, time, column, times = largest_difference(as_elements(read_csv(machine / "tmp" / "oms.csv")),
                                                         expected, expected[0][1:])
    assert times == 1001
    assert difference <= TOLERANCE * max(1.0, abs(expected[1][time][expected[0].index(column)])), (column, time)


def test_a_host_on_an_older_glibc_gets_one_line_naming_what_is_missing(machine, tmp_path):
    """The carried libpython made to ask for a glibc version that no glibc has (GLIBC_9.x in place of its newest,
    GLIBC_2.y, the name's hash no longer matching either): what a machine with an older glibc than the
    build's sees.  The loader, which asks for little, loads; instantiation is refused with one log line."""
    import re

    source = machine / "fmus" / "2" / "wmr_pifc"
    copy = machine / "fmus" / "old_glibc"
    shutil.copytree(source, copy)
    library = copy / "binaries" / "linux64" / "python" / "libpython3.11.so.1.0"
    data = library.read_bytes()
    newest = max(re.findall(rb"GLIBC_2\.\d\d\x00", data))
    wanted = b"GLIBC_9." + newest[8:]
    library.write_bytes(data.replace(newest, wanted))
    _, model, token, vr = fmu_args(machine, 2, "pifc")
    done = in_chroot(machine, "/bin/fmi2_host", "/fmus/old_glibc", model, token, "0.1", "2", "-o", str(vr["u"]))
    assert done.returncode == 2  # fmi2Instantiate refused, not a crash
    lines = [line for line in done.stderr.splitlines() if line.startswith("[")]
    assert len(lines) == 1 and "logStatusFatal" in lines[0], done.stderr
    assert f"version `{wanted[:-1].decode()}' not found" in lines[0], lines[0]
