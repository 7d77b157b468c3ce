"""results.csv and results.npy: every double back bit for bit, the exact header, one copy in memory.

The files are read back with readers independent of the project: Python's csv module and float()
for the CSV (correctly rounded, so a shortest round-trip text gives the same double), numpy's
np.load, pandas and fmpy's own plotting for the NPY.
"""

import csv
import json
import math
import struct
import tracemalloc

import numpy as np
import pyarrow as pa
import pytest

from wmr_cosim.cli import main
from wmr_cosim.orchestrator.master import RunResult
from wmr_cosim.orchestrator.results import CSV_ROWS, RESULTS, RESULTS_NPY, SUMMARY, result_array, write_results

COLUMNS = ["plant.x", "plant.y", "pifc_v.u", "odd.value"]
# Doubles whose text is easy to get wrong: signed zero, the smallest subnormal, the largest finite,
# non-terminating binary fractions, integers past 2**53, the non-finite values a diverging signal shows.
HOSTILE = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 0.1, 1 / 3,
           -2 / 3, 2.0 ** 53 + 2, 1e16, 123456789.12345678, math.pi, -math.e, math.inf, -math.inf, math.nan]


def bits(x):
    return struct.pack("<d", x)


def hostile_result(rows):
    """A result of ``rows`` samples, crossing CSV blocks, every hostile value in every column somewhere."""
    rng = np.random.default_rng(7)
    table = np.empty((rows, 1 + len(COLUMNS)))
    table[:, 0] = 0.1 * np.arange(rows)
    table[:, 1:] = rng.standard_normal((rows, len(COLUMNS))) * np.logspace(-9, 9, len(COLUMNS))
    for j in range(len(COLUMNS)):
        for i, value in enumerate(HOSTILE):
            table[(i * 37 + j * 1001) % rows, 1 + j] = value
    return RunResult(table=table, columns=list(COLUMNS), parameters={}, models={}, links=[], algorithm="gauss-seidel",
                     order=[], step_size=0.1, wall_time_s=0.0, unconnected=[], warnings=[])


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("formats")
    result = hostile_result(2 * CSV_ROWS + 11)
    write_results(result, out, "synthetic.ssp", results="both")
    return result, out


def test_the_csv_reads_back_bit_for_bit_with_its_exact_header(written):
    result, out = written
    with open(out / RESULTS, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time", *COLUMNS]
    body = rows[1:]
    assert len(body) == len(result.table)
    for row, expected in zip(body, result.table):
        assert len(row) == len(expected)
        for text, value in zip(row, expected):
            assert bits(float(text)) == bits(value), (text, value)


def test_the_csv_writes_each_double_in_its_shortest_exact_form(written):
    """Python's repr is the shortest text that reads back to the same double; the file's is no longer."""
    result, out = written
    with open(out / RESULTS, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))[1:]
    for row, expected in zip(rows, result.table):
        for text, value in zip(row, expected):
            if math.isfinite(value):
                digits = lambda s: len(s.lstrip("-").split("e")[0].replace(".", "").strip("0"))  # noqa: E731
                assert digits(text) <= digits(repr(value)), (text, repr(value))


def test_the_npy_is_a_structured_array_of_the_same_table(written):
    result, out = written
    array = np.load(out / RESULTS_NPY, allow_pickle=False)
    assert array.dtype.names == ("time", *COLUMNS)
    assert all(array.dtype[name] == np.dtype("<f8") for name in array.dtype.names)
    assert array.shape == (len(result.table),)
    for j, name in enumerate(array.dtype.names):
        assert array[name].tobytes() == result.table[:, j].tobytes()


def test_pandas_and_fmpy_take_the_npy_as_it_is(written):
    import pandas as pd
    from fmpy.util import create_plotly_figure  # what fmpy.util.plot_result shows

    result, out = written
    array = np.load(out / RESULTS_NPY)
    frame = pd.DataFrame(array)
    assert list(frame.columns) == ["time", *COLUMNS]
    assert frame["plant.y"].to_numpy().tobytes() == result.table[:, 2].tobytes()
    figure = create_plotly_figure(array, names=["plant.x", "pifc_v.u"])
    assert [trace.name for trace in figure.data] == ["plant.x", "pifc_v.u"]
    assert np.asarray(figure.data[1].y).tobytes() == result.table[:, 3].tobytes()


def test_the_summary_lists_the_files_written_and_a_run_in_one_format_removes_the_other(written, tmp_path):
    result, _ = written
    write_results(result, tmp_path, "synthetic.ssp", results="csv")
    assert (tmp_path / RESULTS).is_file()
    write_results(result, tmp_path, "synthetic.ssp", results="npy")
    assert not (tmp_path / RESULTS).exists()  # a stale csv of another run would not match summary.json
    files = json.loads((tmp_path / SUMMARY).read_text())["files"]
    assert set(files) == {RESULTS_NPY}


def test_times_and_data_are_views_of_the_one_table():
    result = hostile_result(10)
    assert np.shares_memory(result.times, result.table) and np.shares_memory(result.data, result.table)
    assert np.shares_memory(result_array(result), result.table)


def test_writing_the_results_holds_no_second_copy_of_them(tmp_path):
    """120 000 steps of 21 signals (20 MB): the CSV is formatted a block at a time, the NPY is a view.

    Bounds: numpy's allocations (tracemalloc sees them) and pyarrow's pool each stay under a quarter
    of the table, where np.column_stack or a whole-table conversion would take all of it again."""
    table = np.random.default_rng(3).standard_normal((120_001, 22))
    result = RunResult(table=table, columns=[f"e.v{i}" for i in range(21)], parameters={}, models={}, links=[],
                       algorithm="gauss-seidel", order=[], step_size=0.1, wall_time_s=0.0, unconnected=[],
                       warnings=[])
    pool = pa.default_memory_pool()
    before = pool.max_memory()
    tracemalloc.start()
    try:
        write_results(result, tmp_path, "synthetic.ssp", results="both")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < table.nbytes / 4, peak
    assert pool.max_memory() - before < table.nbytes / 4 or pool.max_memory() < table.nbytes / 4
    assert np.load(tmp_path / RESULTS_NPY)["e.v20"].tobytes() == table[:, 21].tobytes()


def test_run_writes_the_format_asked_for(paper_ssp, tmp_path, capsys):
    assert main(["run", str(paper_ssp), "--out", str(tmp_path), "--stop-time", "2", "--no-plots", "--results",
                 "npy"]) == 0
    assert "results.npy" in capsys.readouterr().out
    assert not (tmp_path / RESULTS).exists()
    array = np.load(tmp_path / RESULTS_NPY)
    assert array["time"][-1] == pytest.approx(2.0) and len(array) == 21
    assert main(["run", str(paper_ssp), "--out", str(tmp_path), "--stop-time", "2", "--no-plots", "--results",
                 "both"]) == 0
    with open(tmp_path / RESULTS, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(array.dtype.names)
    assert [bits(float(x)) for x in rows[-1]] == [bits(x) for x in np.load(tmp_path / RESULTS_NPY)[-1].tolist()]


def test_run_refuses_an_unknown_results_format(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", "--out", str(tmp_path), "--results", "hdf5"])
    assert e.value.code == 2
    assert "--results: invalid choice: 'hdf5'" in capsys.readouterr().err


def test_writing_the_results_imports_no_library_a_run_without_figures_does_not_need(tmp_path):
    """pyarrow's pa.array imports pandas (0.26 s) to look for its types; the writer goes around it."""
    import subprocess
    import sys

    code = ("import sys, numpy as np\n"
            "from pathlib import Path\n"
            "from wmr_cosim.orchestrator.master import RunResult\n"
            "from wmr_cosim.orchestrator.results import write_results\n"
            "r = RunResult(table=np.ones((50, 3)), columns=['a.x', 'a.y'], parameters={}, models={}, links=[],\n"
            "              algorithm='gauss-seidel', order=[], step_size=0.1, wall_time_s=0.0, unconnected=[],\n"
            "              warnings=[])\n"
            f"write_results(r, Path({str(tmp_path)!r}), 'x.ssp', results='both')\n"
            "print(sorted(m for m in ('pandas', 'matplotlib', 'scipy', 'control') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    assert (tmp_path / RESULTS).is_file() and (tmp_path / RESULTS_NPY).is_file()
