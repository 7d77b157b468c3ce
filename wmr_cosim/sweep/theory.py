"""A sweep of the plant gain k_p against the first-order prediction of the sensitivity models.

Section V of the paper predicts how the inner loop's output moves when the plant's k_p
moves away from the value the controller was tuned on: ``y ~ y0 + sigma dk_p``, sigma the
output sensitivity function (25) of the model (26) (:mod:`wmr_cosim.design.sensitivity`,
``wmr-cosim sensitivity --param k_p --delta D``).  Here the same question is put to the
co-simulation: C-1 with the linear PI (``mode = 1``, no reference filter, so that the loop is
the (24) of the paper) on the plant's velocity, a unit step of the reference (the input r
left at 1), swept over ``plant.k_p1 = k_p0 (1 + delta)``.

The sweep's change of v, ``v(t; delta) - v(t; 0)``, is compared with ``sigma(t) delta k_p0``.
Two things separate them: the second-order term (it grows as delta^2, and the centred
difference of +delta and -delta removes it) and the sampling (the co-simulation runs the
digital PI (18) at h = 0.1 s, the sensitivity model the continuous PI (22); on the nominal
loop they differ by 1.5 % of the peak).  :func:`kp_sensitivity` returns both comparisons.
"""

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..components.build import fmu_path
from ..core import paper_case
from ..design.sensitivity import NominalLoop, sensitivity_response
from ..ssp.systems import SystemDeclaration, write_system
from ..figures import new_figure, save_figure
from .runner import sweep

__all__ = ["KP_LOOP", "KpSensitivity", "kp_sensitivity", "plot_kp_sensitivity"]

# C-1 with the linear PI on the plant's velocity; r held at its start value 1 (unconnected).
KP_LOOP = SystemDeclaration(
    ssp_name="kp_sensitivity.ssp", name="kp_sensitivity", system_name="kp_sensitivity",
    description="C-1 (linear PI, no reference filter) on the velocity of the plant: the loop (24)",
    elements={
        "pifc_v": ("pifc", "C-1, linear PI (17)", {"mode": 1, "ref_filter": 0}),
        "plant": ("plant", "the robot", {"x0": 0.0, "y0": 0.0, "theta0": 0.0}),
    },
    connections=(("pifc_v", "u", "plant", "u1"), ("plant", "v", "pifc_v", "y")),
    stop_time=40.0, step_size=paper_case.H,
)


@dataclass
class KpSensitivity:
    """The swept responses and their first-order prediction.

    Attributes
    ----------
    times : ndarray
    v0 : ndarray
        v of the nominal run (k_p1 = k_p0).
    sigma : ndarray
        sigma(t) = dy/dk_p of the sensitivity model, at the same times.
    deltas : ndarray
    dv : ndarray, shape (len(deltas), len(times))
        v(t; delta) - v0(t), from the sweep.
    predicted : ndarray, same shape
        sigma(t) delta k_p0.
    table : pandas.DataFrame
        The sweep's table (metrics of every run).
    """

    times: np.ndarray
    v0: np.ndarray
    sigma: np.ndarray
    deltas: np.ndarray
    dv: np.ndarray
    predicted: np.ndarray
    table: object
    k_p0: float

    def relative_errors(self):
        """``max |dv - predicted| / max |dv|`` for each delta."""
        return np.max(np.abs(self.dv - self.predicted), axis=1) / np.max(np.abs(self.dv), axis=1)

    def centred_sensitivity(self):
        """``(v(+delta) - v(-delta)) / (2 delta k_p0)`` for each positive delta whose negative was swept too:
        a dict delta -> array over the times, the sweep's own estimate of sigma."""
        out = {}
        for i, d in enumerate(self.deltas):
            j = np.flatnonzero(np.isclose(self.deltas, -d, rtol=0.0, atol=1e-15))
            if d > 0 and j.size:
                out[float(d)] = (self.dv[i] - self.dv[j[0]]) / (2.0 * d * self.k_p0)
        return out


def kp_sensitivity(folder, fmus=None, deltas=(-0.04, -0.02, 0.02, 0.04), scheduler="synchronous", workers=None):
    """Sweep ``plant.k_p1`` over ``k_p0 (1 + delta)`` on :data:`KP_LOOP` and compare with sigma delta k_p0.

    Parameters
    ----------
    folder : path
        Where the system's SSP is written (with copies of the FMUs it holds).
    fmus : path, optional
        Where ``wmr-cosim build`` wrote the FMUs (default: ``folder``).
    deltas : sequence of float
        Relative changes of k_p (0 is added: the nominal run).
    scheduler, workers
        As for :func:`~.runner.sweep`.

    Returns
    -------
    KpSensitivity
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("pifc", "plant"):
        source, target = fmu_path(fmus or folder, name), fmu_path(folder, name)
        if source != target:
            shutil.copy(source, target)
    ssp = write_system(KP_LOOP, folder).path
    k_p0 = paper_case.K_P
    deltas = np.array(sorted(set(float(d) for d in deltas) - {0.0}))
    values = [k_p0] + [k_p0 * (1.0 + d) for d in deltas]
    table = sweep(ssp, grid={"plant.k_p1": values}, scheduler=scheduler, workers=workers, full_results=True,
                  plots=False)
    bad = table[table["status"] != "ok"]
    if len(bad):
        raise RuntimeError(f"run {bad.index[0]} of the k_p sweep did not finish: {bad['reason'].iloc[0]}")
    results = list(table["result"])
    times = results[0].times
    v0 = results[0].signal("plant.v")
    dv = np.array([r.signal("plant.v") - v0 for r in results[1:]])
    loop = NominalLoop(beta=paper_case.BETA, T_sigma0=paper_case.T_SIGMA, k_p0=k_p0)
    response = sensitivity_response(loop, "k_p", "reference", stop_time=float(times[-1]), points=len(times))
    predicted = np.array([response.sigma * d * k_p0 for d in deltas])
    return KpSensitivity(times, v0, response.sigma, deltas, dv, predicted, table.drop(columns="result"), k_p0)


def plot_kp_sensitivity(data, path=None):
    """The swept changes of v over their prediction, and the relative error against delta; return the figure."""
    fig, axes = new_figure(9.0, 7.5, 2, 1, constrained=True)
    top, bottom = axes[:, 0]
    for i, d in enumerate(data.deltas):
        top.plot(data.times, data.dv[i], color=f"C{i}", label=rf"sweep, $k_p$ {100 * d:+g} %")
        top.plot(data.times, data.predicted[i], color=f"C{i}", ls="--", lw=1.0,
                 label=r"$\sigma\,\Delta k_p$" if i == 0 else None)
    top.set_xlabel("time (s)")
    top.set_ylabel(r"$v - v_0$ (m/s)")
    top.set_title(r"unit step of $v_r$, linear PI tuned on $k_{p0}$ = 1: sweep (solid) and first-order "
                  "prediction (dashed)")
    top.legend(fontsize="small", ncol=2)
    errors = data.relative_errors()
    bottom.plot(100 * data.deltas, 100 * errors, "o-", label=r"$\max|\Delta v - \sigma\Delta k_p| / \max|\Delta v|$")
    for d, s in data.centred_sensitivity().items():
        e = np.max(np.abs(s - data.sigma)) / np.max(np.abs(data.sigma))
        bottom.plot([100 * d], [100 * e], "s", color="C3",
                    label=r"centred difference against $\sigma$" if d == min(data.centred_sensitivity()) else None)
    bottom.set_xlabel(r"change of $k_p$ (%)")
    bottom.set_ylabel("relative difference (%)")
    bottom.set_ylim(bottom=0.0)
    bottom.legend(fontsize="small")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.4)
    if path is not None:
        save_figure(fig, path)
    return fig
