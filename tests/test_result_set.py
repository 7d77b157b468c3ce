"""The result files of a run are one set: a signal while they are written leaves all the earlier files,
one during their renames all the new ones, and summary.json lets a reader check which it sees.

The signals are sent in-process at chosen points of the writing (monkeypatched: the figure writer, the
rename), so no timing is involved."""

import json
import os
import shutil
import signal

import pytest

from wmr_cosim import fileio
from wmr_cosim.cli import main
from wmr_cosim.figures import run as run_figures
from wmr_cosim.orchestrator.results import inconsistent_files, write_results
from wmr_cosim.orchestrator.simulate import simulate_ssp

RUN = ["--in-process", "--stop-time", "20", "--quiet"]

# The figures of the paper case (no people in it: not the Intelligent Space's two).
PAPER_FIGURES = [run_figures.FIGURES[key] for key in ("fig7", "fig8", "fig9", "fig10")]


def snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def complete_run(paper_ssp, tmp_path_factory):
    out = tmp_path_factory.mktemp("complete") / "out"
    assert main(["run", str(paper_ssp), "--out", str(out), *RUN, "--stop-time", "10"]) == 0
    return out


@pytest.fixture
def earlier(complete_run, tmp_path):
    """An output folder holding a complete earlier run (with figures) and a failure report after it."""
    out = tmp_path / "out"
    shutil.copytree(complete_run, out)
    (out / "failure.json").write_text('{"status": "failed"}\n')
    assert inconsistent_files(out) == []
    return out


def test_summary_records_every_file_of_the_set(earlier):
    summary = json.loads((earlier / "summary.json").read_text())
    assert set(summary["files"]) == {"results.csv", *PAPER_FIGURES}
    assert summary["files"]["results.csv"]["bytes"] == (earlier / "results.csv").stat().st_size


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_while_the_files_are_written_leaves_all_the_earlier_ones(paper_ssp, earlier, monkeypatch,
                                                                           capsys, signum, status):
    before = snapshot(earlier)
    real_figure, real_stage = run_figures.figure_control, fileio.FileSet.stage
    staged = []

    def figure_then_signal(*args):  # fig9 is written; the signal comes as fig10 is drawn
        if args[2] == 10:
            os.kill(os.getpid(), signum)
        return real_figure(*args)

    def stage(self, path, tmp):
        staged.append(path.name)
        real_stage(self, path, tmp)

    monkeypatch.setattr(run_figures, "figure_control", figure_then_signal)
    monkeypatch.setattr(fileio.FileSet, "stage", stage)
    assert main(["run", str(paper_ssp), "--out", str(earlier), *RUN]) == status
    assert capsys.readouterr().err.startswith(f"wmr-cosim run: interrupted ({signal.Signals(signum).name})")
    # the signal is acted on once fig10 is complete, not inside matplotlib's drawing
    assert staged == ["results.csv", *PAPER_FIGURES]
    assert snapshot(earlier) == before  # results.csv, figures, summary.json, failure.json: all as they were
    assert not [p for p in earlier.iterdir() if p.name.endswith(".part")]


def test_a_signal_during_the_renames_waits_for_the_last_one(paper_ssp, earlier, monkeypatch, capsys):
    before = snapshot(earlier)
    real = os.replace
    renamed = []

    def rename_with_signal(tmp, path):
        if os.path.dirname(path) == str(earlier):
            if not renamed:
                os.kill(os.getpid(), signal.SIGTERM)  # before the first rename (results.csv)
            renamed.append(os.path.basename(path))
        real(tmp, path)

    monkeypatch.setattr(fileio.os, "replace", rename_with_signal)
    assert main(["run", str(paper_ssp), "--out", str(earlier), *RUN]) == 143
    monkeypatch.undo()
    assert capsys.readouterr().err.startswith("wmr-cosim run: interrupted (SIGTERM)")
    assert renamed == ["results.csv", *PAPER_FIGURES, "summary.json"]  # the record last
    after = snapshot(earlier)
    assert "failure.json" not in after  # the set's stale report went with the new set
    assert all(after[name] != before[name] for name in after)  # every file is the new run's
    assert json.loads(after["summary.json"])["stop_time"] == 20.0
    assert inconsistent_files(earlier) == []


def test_a_reader_sees_when_the_renames_were_cut_short(paper_ssp, tmp_path, monkeypatch):
    """A process killed between two renames (here: a rename that fails) leaves a new results.csv next
    to the old summary.json; the digests of summary.json say so."""
    first, second = (simulate_ssp(paper_ssp, stop_time=t, in_process=True) for t in (5, 10))
    write_results(first, tmp_path, paper_ssp)
    real = os.replace

    def fail_on_summary(tmp, path):
        if os.path.basename(path) == "summary.json":
            raise OSError(5, "Input/output error")
        real(tmp, path)

    monkeypatch.setattr(fileio.os, "replace", fail_on_summary)
    with pytest.raises(OSError):
        write_results(second, tmp_path, paper_ssp)
    monkeypatch.undo()
    assert inconsistent_files(tmp_path) == ["results.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv", "summary.json"]  # no .part left


def test_a_file_set_renames_only_once_complete_and_only_in_its_folder(tmp_path):
    other = tmp_path / "other"
    other.mkdir()
    (tmp_path / "a.txt").write_text("old a\n")
    (tmp_path / "stale.json").write_text("{}\n")
    with pytest.raises(RuntimeError):
        with fileio.file_set(tmp_path, remove=["stale.json"]):
            with fileio.atomic_write(tmp_path / "a.txt") as f:
                f.write("new a\n")
            with fileio.atomic_write(other / "c.txt") as f:  # another folder: written at once
                f.write("c\n")
            assert (tmp_path / "a.txt").read_text() == "old a\n"
            raise RuntimeError("interrupted")
    assert snapshot(tmp_path) == {"a.txt": b"old a\n", "stale.json": b"{}\n"}
    assert (other / "c.txt").read_text() == "c\n"
    with fileio.file_set(tmp_path, remove=["stale.json"]) as files:
        for text in ("first\n", "second\n"):  # written twice: the last one counts
            with fileio.atomic_write(tmp_path / "a.txt") as f:
                f.write(text)
        assert files.digests()["a.txt"]["bytes"] == 7
    assert snapshot(tmp_path) == {"a.txt": b"second\n"}
