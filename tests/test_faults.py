"""Bad inputs and faults thrown at ``wmr-cosim``: each is refused with its exit status and one line
naming the culprit, no traceback, and the earlier results in the output folder left byte for byte.

The command line is called in this process (``wmr_cosim.cli.main``) unless the process boundary
is what is tested; the archives are the paper case's, altered one member at a time.
"""

import io
import os
import re
import stat
import struct
import subprocess
import sys
import zipfile

import pytest

from wmr_cosim.archive import UnpackLimits, parse_limits, safe_unpack
from wmr_cosim.cli import main
from wmr_cosim.core.errors import UserError
from wmr_cosim.ssp.paper_case import write_paper_case

EARLIER = {"results.csv": b"time,plant.x\n0,1\n", "summary.json": b'{"status": "ok"}\n',
           "failure.json": b'{"status": "failed"}\n', "results.partial.csv": b"time\n0\n"}


@pytest.fixture(scope="module")
def paper_ssp(fmu_dir):
    return write_paper_case(fmu_dir).path


@pytest.fixture
def out(tmp_path):
    """An output folder holding the files of an earlier run."""
    folder = tmp_path / "out"
    folder.mkdir()
    for name, data in EARLIER.items():
        (folder / name).write_bytes(data)
    return folder


def snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())} if folder.is_dir() else None


def wmr(capsys, *args):
    """``wmr-cosim ARGS`` in this process: (exit status, stderr)."""
    try:
        status = main([str(a) for a in args])
    except SystemExit as e:  # argparse
        status = e.code
    captured = capsys.readouterr()
    return status, captured.err


def assert_refused(capsys, out, args, status, *culprits):
    """Run ``args``; check the status, one line naming every culprit, no traceback, ``out`` untouched."""
    before = snapshot(out)
    code, err = wmr(capsys, *args)
    assert code == status, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for culprit in culprits:
        assert culprit in lines[0], err
    assert snapshot(out) == before
    return lines[0]


# -- altered archives ---------------------------------------------------------------------------


# Deflate level of the altered copies: each is read once, and level 1 writes them twice as fast
# as the default 6 (a rewritten SSP in 36 ms, not 72; 600 MiB of zeros in 1 s, not 2).
FAST = 1


def rewrite_zip(source, target, edit):
    """Copy the zip ``source`` to ``target`` through ``edit(info, data, archive) -> (info, data) or None``.

    Each member keeps its compression method (deflated ones at level :data:`FAST`)."""
    with zipfile.ZipFile(source) as z, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED, compresslevel=FAST) as out:
        for info in z.infolist():
            kept = edit(info, z.read(info), out)
            if kept is not None:
                out.writestr(*kept, compresslevel=FAST)
    return target


def zip_bytes(source_bytes, edit):
    buffer = io.BytesIO()
    rewrite_zip(io.BytesIO(source_bytes), buffer, edit)
    return buffer.getvalue()


def in_fmu(fmu, edit):
    """An SSP edit that applies ``edit`` to the members of the SSP member ``fmu``."""
    def ssp_edit(info, data, _):
        return (info, zip_bytes(data, edit)) if info.filename == fmu else (info, data)
    return ssp_edit


def write_zeros(archive, name, size):
    """A member of ``size`` zero bytes, written in chunks, deflated at the archive's level :data:`FAST`
    (it compresses about 230 times)."""
    with archive.open(name, "w", force_zip64=True) as f:
        for _ in range(size // 2**22):
            f.write(bytes(2**22))


def declaring(fmu, name, size):
    """An SSP edit: the FMU ``fmu`` gains a 1 kB member ``name`` whose headers declare ``size`` bytes unpacked.

    What a member of that size shows the unpacker before a byte of it is read: its declared size,
    which is what is refused.  600 MiB of real zeros would cost seconds to deflate.  A smaller
    ``size`` makes a member that holds more than it declares."""
    def ssp_edit(info, data, _):
        if info.filename != fmu:
            return info, data
        patched = bytearray(zip_bytes(data, lambda i, d, archive: (archive.writestr(name, bytes(1024))
                                                                   if i.filename == "modelDescription.xml" else None)
                                      or (i, d)))
        encoded = name.encode()
        # local header: uncompressed size at 22, name length at 26, name at 30; central directory: 24, 28, 46
        for signature, size_at, length_at, name_at in ((b"PK\x03\x04", 22, 26, 30), (b"PK\x01\x02", 24, 28, 46)):
            start = patched.find(signature)
            while start >= 0:
                length = struct.unpack_from("<H", patched, start + length_at)[0]
                if patched[start + name_at:start + name_at + length] == encoded:
                    struct.pack_into("<I", patched, start + size_at, size)
                start = patched.find(signature, start + 4)
        with zipfile.ZipFile(io.BytesIO(bytes(patched))) as z:
            assert z.getinfo(name).file_size == size
        return info, bytes(patched)
    return ssp_edit


def adding(name, size, after):
    """An edit that adds ``name`` with ``size`` zero bytes after the member ``after``."""
    def edit(info, data, archive):
        if info.filename == after:
            write_zeros(archive, name, size)
        return info, data
    return edit


def dropping(prefix):
    return lambda info, data, _: None if info.filename.startswith(prefix) else (info, data)


def replacing(name, change):
    return lambda info, data, _: (info, change(data)) if info.filename == name else (info, data)


def special(name, kind, content=b"x"):
    """An edit that turns member ``name`` into a Unix file of type ``kind`` (stat.S_IF*)."""
    def edit(info, data, _):
        if info.filename != name:
            return info, data
        member = zipfile.ZipInfo(name)
        member.create_system = 3
        member.external_attr = (kind | 0o644) << 16
        return member, content
    return edit


def flip_a_byte(member):
    """Corrupt the stored bytes of ``member`` (written without compression): a bad CRC."""
    def edit(info, data, archive):
        if info.filename == member:
            info = zipfile.ZipInfo(member)
            info.compress_type = zipfile.ZIP_STORED
            archive.writestr(info, data)
            return None
        return info, data

    def corrupt(path):
        raw = bytearray(path.read_bytes())
        with zipfile.ZipFile(path) as z:
            info = z.getinfo(member)
        start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
        raw[start + info.compress_size // 2] ^= 0xFF
        path.write_bytes(bytes(raw))
    return edit, corrupt


PIFC = "resources/wmr_pifc.fmu"
MiB = 2**20

# (id, edit of the SSP, extra CLI arguments, culprits the message must name)
ARCHIVE_CASES = [
    ("referenced member over the member limit", declaring(PIFC, "resources/big.bin", 600 * MiB),
     [], ["wmr_pifc.fmu", "'resources/big.bin'", "unpacks to 600.0 MiB", "limit of 512.0 MiB per member"]),
    ("member holding more than it declares", declaring(PIFC, "resources/extra.bin", 10),
     [], ["wmr_pifc.fmu", "cannot unpack member 'resources/extra.bin'"]),
    ("member over a lowered member limit", in_fmu(PIFC, adding("resources/big.bin", 8 * MiB, "modelDescription.xml")),
     ["--unpack-limits", "member=4M"], ["'resources/big.bin'", "per member"]),
    ("zip bomb ratio", in_fmu(PIFC, adding("resources/big.bin", 8 * MiB, "modelDescription.xml")),
     ["--unpack-limits", "ratio=50"], ["'resources/big.bin'", "expands", "limit of 50"]),
    ("total over the limit", in_fmu(PIFC, adding("resources/big.bin", 8 * MiB, "modelDescription.xml")),
     ["--unpack-limits", "total=6M,ratio=1e4"], ["wmr_pifc.fmu", "per archive"]),
    ("SSP member over a lowered member limit", lambda info, data, _: (info, data), ["--unpack-limits", "member=200k"],
     ["bad.ssp: member 'resources/wmr_", "per member"]),
    ("symbolic link referenced", special("resources/pifc_v.ssv", stat.S_IFLNK, b"/etc/passwd"), [],
     ["'resources/pifc_v.ssv'", "symbolic link"]),
    ("symbolic link anywhere", special("resources/wmr_cosim_build.json", stat.S_IFLNK, b"/etc/passwd"), [],
     ["'resources/wmr_cosim_build.json'", "symbolic link"]),
    ("FIFO member", special("resources/plant.ssv", stat.S_IFIFO), [], ["'resources/plant.ssv'", "FIFO"]),
    ("device member", special("resources/plant.ssv", stat.S_IFCHR), [], ["'resources/plant.ssv'", "device"]),
    ("symbolic link inside an FMU", in_fmu(PIFC, special("resources/slavemodule.txt", stat.S_IFLNK, b"/etc/passwd")),
     [], ["wmr_pifc.fmu", "'resources/slavemodule.txt'", "symbolic link"]),
    ("FMU without its binary", in_fmu(PIFC, dropping("binaries/linux64")), [],
     ["wmr_pifc.fmu", "no binary", "binaries/linux64/wmr_pifc.so"]),
    ("FMU whose binary is no library", in_fmu(PIFC, replacing("binaries/linux64/wmr_pifc.so", lambda d: b"\0" * 64)),
     [], ["pifc_v", "wmr_pifc.fmu", "cannot load"]),
    ("FMU that is no zip", replacing(PIFC, lambda d: b"not a zip at all"), [], ["wmr_pifc.fmu", "not an FMU"]),
    ("FMU member leaving the archive", in_fmu(PIFC, adding("../escape.txt", 0, "modelDescription.xml")), [],
     ["wmr_pifc.fmu", "'../escape.txt'", "'..' component"]),
    ("FMU without a model description", in_fmu(PIFC, dropping("modelDescription.xml")), [],
     ["wmr_pifc.fmu", "not a valid FMU"]),
]


@pytest.mark.parametrize("edit, extra, culprits", [c[1:] for c in ARCHIVE_CASES], ids=[c[0] for c in ARCHIVE_CASES])
def test_bad_archives_are_refused(paper_ssp, tmp_path, out, capsys, edit, extra, culprits):
    ssp = rewrite_zip(paper_ssp, tmp_path / "bad.ssp", edit)
    assert_refused(capsys, out, ["run", ssp, "--out", out, "--stop-time", 1, "--no-plots", *extra], 2, *culprits)
    assert not list(tmp_path.glob("escape.txt"))


def test_a_corrupt_fmu_binary_is_refused_by_its_crc(paper_ssp, fmu_dir, tmp_path, out, capsys):
    edit, corrupt = flip_a_byte("binaries/linux64/wmr_pifc.so")
    fmu = rewrite_zip(fmu_dir / "wmr_pifc.fmu", tmp_path / "wmr_pifc.fmu", edit)
    corrupt(fmu)
    ssp = rewrite_zip(paper_ssp, tmp_path / "bad.ssp", replacing(PIFC, lambda d: fmu.read_bytes()))
    assert_refused(capsys, out, ["run", ssp, "--out", out, "--stop-time", 1, "--no-plots"], 2,
                   "wmr_pifc.fmu", "'binaries/linux64/wmr_pifc.so'", "Bad CRC-32")


def test_members_nothing_refers_to_are_not_unpacked(paper_ssp, tmp_path, capsys):
    """Members beyond the limits that nothing refers to (in the SSP, and in an FMU outside its
    model description, resources and this platform's binaries) are not unpacked, so not refused."""
    ssp = rewrite_zip(paper_ssp, tmp_path / "big.ssp", adding("resources/unused.bin", 8 * MiB, "SystemStructure.ssd"))
    ssp = rewrite_zip(ssp, tmp_path / "big2.ssp", in_fmu(PIFC, adding("documentation/big.bin", 8 * MiB,
                                                                      "modelDescription.xml")))
    code, err = wmr(capsys, "run", ssp, "--out", tmp_path / "o", "--stop-time", 1, "--no-plots", "--quiet",
                    "--unpack-limits", "member=4M", "--in-process")  # loads the FMUs, runs none (one library each)
    assert code == 0, err


@pytest.mark.parametrize("python, culprit", [
    (b"import no_such_module_xyz\n", "No module named 'no_such_module_xyz'"),
    (b"raise RuntimeError('broken on purpose')\n", "broken on purpose"),
])
def test_an_fmu_whose_python_fails_at_import_is_refused_with_its_message(paper_ssp, tmp_path, python, culprit):
    """In a fresh process: pythonfmu's interpreter keeps the modules an earlier instance imported."""
    def before_the_entry_module(info, data, _):  # pythonfmu's slave module, the one .py at the top of resources
        entry = info.filename.startswith("resources/") and info.filename.count("/") == 1 and info.filename.endswith(".py")
        return info, python + data if entry else data
    ssp = rewrite_zip(paper_ssp, tmp_path / "bad.ssp", in_fmu(PIFC, before_the_entry_module))
    r = subprocess.run([sys.executable, "-m", "wmr_cosim", "run", str(ssp), "--out", str(tmp_path / "o"),
                        "--stop-time", "1", "--no-plots"], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.count("\n") == 1 and "pifc_v: wmr_pifc.fmu cannot be instantiated" in r.stderr, r.stderr
    assert culprit in r.stderr and not (tmp_path / "o" / "results.csv").exists()


def test_a_fifo_given_as_the_ssp_is_refused_without_blocking(tmp_path, out, capsys):
    fifo = tmp_path / "system.ssp"
    os.mkfifo(fifo)
    assert_refused(capsys, out, ["run", fifo, "--out", out], 2, str(fifo), "not a regular file")
    os.mkfifo(tmp_path / "system.ssd")
    assert_refused(capsys, out, ["run", tmp_path / "system.ssd", "--out", out], 2, "system.ssd", "not a regular file")


@pytest.mark.parametrize("text, message", [
    ("member=1X", "bad value '1X' for member"), ("size=1", "unknown limit 'size'"), ("ratio=0", "ratio must be > 0"),
    ("ratio=nan", "ratio must be > 0"), ("members=1.5", "bad value '1.5' for members"),
])
def test_bad_unpack_limits(tmp_path, out, capsys, text, message):
    assert_refused(capsys, out, ["run", "--out", out, "--unpack-limits", text], 2, "--unpack-limits", message)


def test_unpack_limits_read_sizes_with_units():
    assert parse_limits("member=3k, total=2G,ratio=7.5,members=9") == UnpackLimits(3 * 1024, 2 * 2**30, 7.5, 9)
    assert parse_limits("") == UnpackLimits()


def test_safe_unpack_stops_at_the_member_count(tmp_path):
    with zipfile.ZipFile(tmp_path / "many.zip", "w") as z:
        for i in range(20):
            z.writestr(f"f{i}", b"")
    with pytest.raises(UserError, match="20 members, more than the limit of 10"):
        safe_unpack(tmp_path / "many.zip", tmp_path / "x", limits=UnpackLimits(members=10))
    assert safe_unpack(tmp_path / "many.zip", tmp_path / "x", include=lambda n: n == "f3") == ["f3"]
    assert [p.name for p in (tmp_path / "x").iterdir()] == ["f3"]


def test_duplicate_members_are_refused(tmp_path):
    with pytest.warns(UserWarning), zipfile.ZipFile(tmp_path / "dup.zip", "w") as z:
        z.writestr("a", b"1")
        z.writestr("a", b"2")
    with pytest.raises(UserError, match=re.escape("member 'a' appears twice")):
        safe_unpack(tmp_path / "dup.zip", tmp_path / "x")


# -- refused before the simulation: times, output folder, values -------------------------------


def ssd_edit(change):
    return replacing("SystemStructure.ssd", lambda d: change(d.decode()).encode())


RUN_CASES = [
    ("stop time NaN", ["--stop-time", "nan"], ["--stop-time", "'nan' is not a finite number"]),
    ("stop time inf", ["--stop-time", "inf"], ["--stop-time", "'inf' is not a finite number"]),
    ("stop time with underscores", ["--stop-time", "1_0"], ["--stop-time", "'1_0'"]),
    ("stop time below one step", ["--stop-time", "1e-9"], ["stop time 1e-09 s is less than one step of 0.1 s"]),
    ("stop time 0.04", ["--stop-time", "0.04"], ["less than one step"]),
    ("stop time not whole steps", ["--stop-time", "1.05"], ["stop time 1.05 s is not a whole number of steps"]),
    ("negative stop time", ["--stop-time", "-5"], ["stop time -5 s is less than one step"]),
    ("step NaN", ["--step", "nan"], ["--step", "not a finite number"]),
    ("step zero", ["--step", "0"], ["step size 0 s is not allowed"]),
    ("bound inf", ["--bound", "inf"], ["--bound", "not a finite number"]),
    ("bound zero", ["--bound", "0"], ["bound 0 is not allowed"]),
    ("integer wraps to 1", ["--set", "pifc_v.mode=4294967297"], ["pifc_v.mode=4294967297", "-2147483648..2147483647"]),
    ("integer wraps to 0", ["--set", "planner.n_obstacles=4294967296"], ["n_obstacles", "-2147483648..2147483647"]),
    ("integer 2**31", ["--set", "pifc_v.mode=2147483648"], ["pifc_v.mode", "2147483647"]),
    ("integer with underscore", ["--set", "pifc_v.mode=0_1"], ["bad value '0_1' for mode"]),
    ("integer in Arabic-Indic digits", ["--set", "pifc_v.mode=\u0661"], ["for mode"]),
    ("integer as a float", ["--set", "pifc_v.mode=1.0"], ["bad value '1.0' for mode"]),
    ("real with underscores", ["--set", "planner.speed=0_02"], ["bad value '0_02' for speed"]),
    ("real infinity", ["--set", "planner.speed=infinity"], ["bad value 'infinity' for speed"]),
    ("real NaN", ["--set", "planner.speed=nan"], ["bad value 'nan' for speed"]),
    ("real hexadecimal", ["--set", "planner.speed=0x1p-4"], ["bad value '0x1p-4' for speed"]),
    ("unknown element", ["--set", "planer.speed=1"], ["unknown element 'planer'", "did you mean 'planner'"]),
    ("unknown parameter", ["--set", "planner.sped=1"], ["no parameter 'sped'"]),
    ("an output is no parameter", ["--set", "plant.x=1"], ["plant.x is a output"]),
    ("no equals sign", ["--set", "planner.speed"], ["expected element.parameter=value"]),
]


@pytest.mark.parametrize("args, culprits", [c[1:] for c in RUN_CASES], ids=[c[0] for c in RUN_CASES])
def test_bad_run_settings_are_refused_before_the_run(paper_ssp, out, capsys, args, culprits):
    assert_refused(capsys, out, ["run", paper_ssp, "--out", out, "--no-plots", *args], 2, *culprits)


SSD_CASES = [
    ("stopTime INF", lambda t: re.sub(r'stopTime="[^"]*"', 'stopTime="INF"', t), ["stopTime INF is not a finite number"]),
    ("stopTime NaN", lambda t: re.sub(r'stopTime="[^"]*"', 'stopTime="NaN"', t), ["stopTime NaN is not a finite number"]),
    ("startTime -INF", lambda t: re.sub(r'startTime="[^"]*"', 'startTime="-INF"', t), ["startTime -INF"]),
    ("stopTime 1e-9", lambda t: re.sub(r'stopTime="[^"]*"', 'stopTime="1e-9"', t), ["less than one step"]),
]


@pytest.mark.parametrize("change, culprits", [c[1:] for c in SSD_CASES], ids=[c[0] for c in SSD_CASES])
def test_bad_default_experiments_are_refused(paper_ssp, tmp_path, out, capsys, change, culprits):
    ssp = rewrite_zip(paper_ssp, tmp_path / "bad.ssp", ssd_edit(change))
    assert_refused(capsys, out, ["run", ssp, "--out", out, "--no-plots"], 2, *culprits)


def test_output_folders_that_cannot_hold_results_are_refused_first(paper_ssp, tmp_path, out, capsys):
    assert_refused(capsys, out, ["run", paper_ssp, "--out", "/proc/self", "--stop-time", 1], 2, "/proc/self")
    assert_refused(capsys, out, ["run", paper_ssp, "--out", tmp_path / ("x" * 300), "--stop-time", 1], 2,
                   "xxxx", "cannot create the folder")
    assert_refused(capsys, out, ["run", paper_ssp, "--out", "", "--stop-time", 1], 2, "--out", "empty")
    folder = tmp_path / "taken"
    (folder / "results.csv").mkdir(parents=True)
    assert_refused(capsys, out, ["run", paper_ssp, "--out", folder, "--stop-time", 1, "--no-plots"], 2,
                   "results.csv exists and is not a regular file")
    (tmp_path / "plots" / "fig8_trajectory.png").mkdir(parents=True)
    assert_refused(capsys, out, ["run", paper_ssp, "--out", tmp_path / "plots", "--stop-time", 1], 2,
                   "fig8_trajectory.png")
    if os.geteuid() != 0:  # root writes anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        assert_refused(capsys, out, ["run", paper_ssp, "--out", locked, "--stop-time", 1], 2, "cannot write files")


TUNE = ["--beta", "4", "--t-sigma", "1", "--k-p", "1", "--h", "0.1", "--b-e", "0.3"]


def with_(args, **changes):
    args = list(args)
    for flag, value in changes.items():
        args[args.index("--" + flag.replace("_", "-")) + 1] = value
    return args


DESIGN_CASES = [
    ("tune tiny T_sigma", ["tune", *with_(TUNE, t_sigma="1e-300")], ["--t-sigma: T_sigma = 1e-300", "1e-09 to 1e+09"]),
    ("tune huge T_sigma tiny k_p", ["tune", *with_(TUNE, t_sigma="1e300", k_p="1e-300")], ["--t-sigma: T_sigma = 1e+300"]),
    ("tune huge B_e", ["tune", *with_(TUNE, b_e="1e308", k_p="1e-10")], ["--b-e: B_e = 1e+308", "1e-12 to 1e+12"]),
    ("tune beta NaN", ["tune", *with_(TUNE, beta="nan")], ["--beta", "not a finite number"]),
    ("tune underscores", ["tune", *with_(TUNE, h="0_1")], ["--h", "'0_1'"]),
    ("sensitivity tiny T_sigma", ["sensitivity", "--param", "k_p", "--input", "reference", "--t-sigma", "1e-300",
                                  "--out", "{out}"], ["T_sigma = 1e-300"]),
    ("sensitivity huge T_sigma", ["sensitivity", "--param", "T_sigma", "--input", "disturbance", "--t-sigma",
                                  "1e300", "--out", "{out}"], ["T_sigma = 1e+300"]),
    ("design tiny band", ["design", "--out", "{out}", "--band", "1e-300", "--points", "3"], ["band = 1e-300", "1e-06 <= band"]),
    ("design points beyond 32 bits", ["design", "--out", "{out}", "--points", "4294967297"], ["--points"]),
]


@pytest.mark.parametrize("args, culprits", [c[1:] for c in DESIGN_CASES], ids=[c[0] for c in DESIGN_CASES])
def test_design_tools_at_extreme_values_name_the_parameter(out, capsys, args, culprits):
    args = [a.format(out=out) for a in args]
    assert_refused(capsys, out, args, 2, *culprits)


def test_an_fmu_whose_loader_is_cut_short_is_refused_in_one_line_not_a_sigbus(paper_ssp, tmp_path, capsys):
    """Loading it would map pages past its end: the process would die of a SIGBUS (exit 135), with no word."""
    def cut(info, data, _):
        return (info, data[:1000]) if info.filename == "binaries/linux64/wmr_pifc.so" else (info, data)
    ssp = rewrite_zip(paper_ssp, tmp_path / "cut.ssp", in_fmu(PIFC, cut))
    out = tmp_path / "o"
    code, err = wmr(capsys, "run", ssp, "--out", out, "--stop-time", 1, "--no-plots")
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert "pifc_v: cannot load the binary of wmr_pifc.fmu: binaries/linux64/wmr_pifc.so is 1000 bytes" in err, err
    assert not (out / "results.csv").exists()
