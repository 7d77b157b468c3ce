"""Write ``paper_case_ref.csv``, the frozen reference of the paper case, or measure what moves it.

    python tests/data/make_paper_case_ref.py                 # (re)write paper_case_ref.csv
    python tests/data/make_paper_case_ref.py --sensitivity   # how small changes of the math move it

The reference is the loop of Fig. 3 computed in one process from the core math
(``wmr_cosim.core.closed_loop``, Gauss-Seidel, the paper case of docs/cosimulation.md),
1200 s at h = 0.1 s, kept every 10 s: time, the robot's pose and speed (plant x, y, theta, v),
the control signals (u1 = pifc_v.u, u2 = pifc_theta.u) and the reference point
(planner x_r, y_r), each with 17 significant digits. The three figures the docs publish
(distance to the goal at the end, largest and rms tracking error over all 12 001 rows) are
printed with it. ``tests/test_paper_case_reference.py`` runs the co-simulation of the FMUs
and compares it with this file.

Run it once, when a change of the results is intended and understood; the commit that changes
the file says why.
"""

import argparse
import csv
import math
import sys
from contextlib import contextmanager
from pathlib import Path
from unittest import mock

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent))  # run from a clone without installing

from wmr_cosim.core import fuzzy, planner, potential_field  # noqa: E402
from wmr_cosim.core.closed_loop import paper_case_setup, simulate_closed_loop  # noqa: E402

FILE = HERE / "paper_case_ref.csv"
EVERY = 100  # rows: every 10 s at h = 0.1 s
COLUMNS = {  # column of paper_case_ref.csv -> signal of results.csv
    "x": "plant.x", "y": "plant.y", "theta": "plant.theta", "v": "plant.v",
    "u1": "pifc_v.u", "u2": "pifc_theta.u", "x_r": "planner.x_r", "y_r": "planner.y_r",
}
STOP_TIME, STEP = 1200.0, 0.1


def run():
    times, signals = simulate_closed_loop(paper_case_setup(), STOP_TIME, STEP)
    return times, signals


def figures(signals, goal=(1.0, 11.0)):
    """Final distance to the goal, largest and rms tracking error sqrt(e_x^2 + e_y^2) (m)."""
    errors = [math.hypot(ex, ey) for ex, ey in zip(signals["planner.e_x"], signals["planner.e_y"])]
    final = math.hypot(signals["plant.x"][-1] - goal[0], signals["plant.y"][-1] - goal[1])
    return final, max(errors), math.sqrt(sum(e * e for e in errors) / len(errors))


def write(times, signals):
    with open(FILE, "w", newline="\n") as f:
        out = csv.writer(f, lineterminator="\n")
        out.writerow(["time", *COLUMNS])
        for k in range(0, len(times), EVERY):
            out.writerow([f"{times[k]:.12g}"] + [repr(signals[s][k]) for s in COLUMNS.values()])


# -- sensitivity: each entry patches the core in one small way -----------------------------------


def _field_with_exponent(power):
    def field(sources, x, y):  # (9) with |p - c|^power in place of |p - c|^2
        rx = ry = 0.0
        for cx, cy, q in sources:
            dx, dy = x - cx, y - cy
            k = q / (dx * dx + dy * dy) ** (power / 2.0)
            rx += k * dx
            ry += k * dy
        return rx, ry
    return field


def _table_with(de_term, e_term, out_term):
    rows = []
    for de, row in fuzzy.TABLE_I:
        row = list(row)
        if de == de_term:
            row[fuzzy.INPUT_TERMS.index(e_term)] = out_term
        rows.append((de, tuple(row)))
    return tuple(rows)


@contextmanager
def _patched(name):
    kind, _, value = name.partition(" ")
    if kind == "field-exponent":
        changed = _field_with_exponent(float(value))
        with mock.patch.object(potential_field, "field", changed), mock.patch.object(planner, "field", changed):
            yield
    elif kind == "table-I":  # de,e->out
        de, e, out = value.replace("->", ",").split(",")
        with mock.patch.object(fuzzy.FuzzyBlock.__init__, "__defaults__", (_table_with(de, e, out),)):
            yield
    elif kind == "singleton-m":
        with mock.patch.object(fuzzy.FuzzyBlockParameters, "singletons", _scaled_m(float(value))):
            yield
    else:
        raise ValueError(name)


def _scaled_m(m):
    original = fuzzy.FuzzyBlockParameters.singletons

    def singletons(self):
        s = list(original(self))
        s[2], s[4] = -m * self.B_du, m * self.B_du
        return tuple(s)
    return singletons


CHANGES = (
    "field-exponent 2.02", "field-exponent 1.98",
    "table-I ZE,PS->PM", "table-I PS,ZE->PM", "table-I NB,NB->NM",
    "singleton-m 0.81",
)


def sensitivity():
    times, base = run()
    print("change                    final (m)  max (m)   rms (m)   largest |dx|,|dy| on the 10 s rows (m)")
    print(f"{'(none)':25s} " + "  ".join(f"{v:.6f}" for v in figures(base)))
    for change in CHANGES:
        with _patched(change):
            _, signals = run()
        rows = range(0, len(times), EVERY)
        moved = max(max(abs(signals[s][k] - base[s][k]) for k in rows) for s in ("plant.x", "plant.y"))
        print(f"{change:25s} " + "  ".join(f"{v:.6f}" for v in figures(signals)) + f"  {moved:.3g}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sensitivity", action="store_true", help="print how small changes move the figures")
    if parser.parse_args().sensitivity:
        sensitivity()
        return
    times, signals = run()
    write(times, signals)
    final, largest, rms = figures(signals)
    print(f"wrote {FILE}: final distance {final:.6f} m, largest tracking error {largest:.6f} m, rms {rms:.6f} m")


if __name__ == "__main__":
    main()
