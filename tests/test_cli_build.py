"""``wmr-cosim build``."""

import subprocess
import sys

from wmr_cosim.cli import main


def test_build_writes_the_four_fmus_then_keeps_them(tmp_path, capsys):
    assert main(["build", "--out", str(tmp_path / "fmus")]) == 0
    out = capsys.readouterr().out.splitlines()
    names = ["wmr_plant", "wmr_pifc", "wmr_planner", "wmr_disturbance"]
    assert out[:4] == [f"wrote {tmp_path / 'fmus' / n}.fmu" for n in names]
    assert main(["build", "--out", str(tmp_path / "fmus")]) == 0
    assert capsys.readouterr().out.splitlines()[:4] == [f"up to date {tmp_path / 'fmus' / n}.fmu" for n in names]


def test_bad_output_folder_is_one_line_and_status_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    r = subprocess.run([sys.executable, "-m", "wmr_cosim", "build", "--out", str(f)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [f"wmr-cosim build: error: --out {f}: exists and is not a folder"]
    r = subprocess.run([sys.executable, "-m", "wmr_cosim", "build"], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--out" in r.stderr


def test_an_internal_fault_exits_1_with_the_traceback(tmp_path, capsys, monkeypatch):
    import wmr_cosim.components.build as build

    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(build, "build_all", broken)
    assert main(["build", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "RuntimeError: a bug" in err and "internal error" in err
