"""Parameter studies: the co-simulated loop over many parameter values, on Dask.

* :mod:`.plan`: grids, ranges and Monte Carlo draws, and the table of runs they make;
* :mod:`.worker`: runs inside a worker process, each system loaded once and reset between runs;
* :mod:`.metrics`: the summary of a run (a row of ``sweep.csv``);
* :mod:`.runner`: :func:`sweep`, the runs handed out to a local Dask cluster or a scheduler;
* :mod:`.plots`: the figures of a sweep;
* :mod:`.theory`: a sweep of the plant gain against the first-order prediction of the
  sensitivity models (:mod:`wmr_cosim.design.sensitivity`).

From Python::

    from wmr_cosim.sweep import sweep
    table = sweep("results/fmus/paper_case.ssp", out="beta", grid=["pifc_v.beta=3,4,5"], stop_time=60)
"""

from .runner import SweepInterrupted, read_sweep_csv, sweep

__all__ = ["sweep", "read_sweep_csv", "SweepInterrupted"]
