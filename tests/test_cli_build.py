"""``wmr-cosim build``."""

import zipfile

import pytest

from wmr_cosim.cli import main


def test_build_writes_the_six_self_contained_fmus_then_keeps_them(cli_build):
    """The session's build (tests/conftest.py): two runs of the command on a folder that did not exist."""
    folder = cli_build.folder
    names = ["wmr_plant", "wmr_pifc", "wmr_planner", "wmr_disturbance", "wmr_is_positioning", "wmr_pedestrians"]
    kind = "(self-contained: carries its Python)"
    assert cli_build.first.status == 0
    assert cli_build.first.lines[:6] == [f"wrote {folder / n}.fmu {kind}" for n in names]
    assert cli_build.second.status == 0
    assert cli_build.second.lines[:6] == [f"up to date {folder / n}.fmu {kind}" for n in names]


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


def test_a_python_without_its_shared_library_builds_the_small_fmus_and_says_so_in_one_line(tmp_path, monkeypatch,
                                                                                            capsys):
    from wmr_cosim.cli import main
    from wmr_cosim.components import loader

    monkeypatch.setattr(loader.sysconfig, "get_config_var",
                        lambda name, real=loader.sysconfig.get_config_var: 0 if name == "Py_ENABLE_SHARED" else real(name))
    monkeypatch.setenv("WMR_COSIM_CACHE", str(tmp_path / "cache"))
    assert main(["build", "--out", str(tmp_path / "out")]) == 0
    out, err = capsys.readouterr()
    assert err.splitlines() == ["warning: the FMUs run only in hosts that run Python: this Python has no shared "
                                "libpython (it was built without --enable-shared)"]
    assert out.count("(runs only in hosts that run Python)") == 6
    with zipfile.ZipFile(tmp_path / "out" / "wmr_plant.fmu") as z:
        assert not any("/python/" in n for n in z.namelist())


def test_build_says_which_fmus_it_made(tmp_path, monkeypatch, capsys):
    from wmr_cosim.cli import main

    monkeypatch.setenv("WMR_COSIM_CACHE", str(tmp_path / "cache"))
    assert main(["build", "--out", str(tmp_path / "small"), "--machine-python"]) == 0
    assert capsys.readouterr().out.count("(uses the machine's Python)") == 6
    with zipfile.ZipFile(tmp_path / "small" / "wmr_pifc.fmu") as z:
        assert not any("/python/" in n for n in z.namelist())
