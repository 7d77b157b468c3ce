"""``wmr-cosim build``."""

import pytest

from wmr_cosim.cli import main


def test_build_writes_the_four_fmus_then_keeps_them(cli_build):
    """The session's build (tests/conftest.py): two runs of the command on a folder that did not exist."""
    folder = cli_build.folder
    names = ["wmr_plant", "wmr_pifc", "wmr_planner", "wmr_disturbance"]
    assert cli_build.first.status == 0
    assert cli_build.first.lines[:4] == [f"wrote {folder / n}.fmu" for n in names]
    assert cli_build.second.status == 0
    assert cli_build.second.lines[:4] == [f"up to date {folder / n}.fmu" for n in names]


def test_bad_output_folder_is_one_line_and_status_2(tmp_path, capsys):
    """In-process; a user error's status through the process: tests/test_cli_run.py."""
    f = tmp_path / "file"
    f.write_text("")
    assert main(["build", "--out", str(f)]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        f"wmr-cosim build: error: --out {f}: exists and is not a folder"]


def test_build_without_out_is_one_line_and_status_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["build"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and len(err.strip().splitlines()) == 1 and "--out" in err


def test_an_internal_fault_exits_1_with_the_traceback(tmp_path, capsys, monkeypatch):
    import wmr_cosim.components.build as build

    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(build, "build_all", broken)
    assert main(["build", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "RuntimeError: a bug" in err and "internal error" in err
