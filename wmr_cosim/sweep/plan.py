"""What a sweep runs: the parameter axes from the command line and the table of runs they make.

* ``--grid element.param=v1,v2,...`` and ``--range element.param=start:stop:count`` are axes;
  several combine as their outer product, the first axis varying slowest.
* ``--monte-carlo element.param=normal:rel_sd`` or ``uniform:rel_half_width`` draws ``--samples``
  values around the parameter's nominal value (the SSP's binding, else the FMU's start
  value): ``nominal (1 + rel_sd z)``, z standard normal, or ``nominal (1 + w u)``, u uniform
  on [-1, 1].  Several parameters are drawn independently.  The draws come from one NumPy
  generator (PCG64) seeded with ``--seed``, made once for the whole sweep before any run, so
  the table depends on the seed alone.  With axes as well, every grid point takes the same
  draws (common random numbers: grid points differ by their axes only).

Runs are numbered from 0 in the order of the table; a run's number and parameters are its
identity for ``--resume``.
"""

from dataclasses import dataclass

import numpy as np

from ..core.errors import UserError
from ..numerals import parse_integer, parse_real

__all__ = ["Axis", "Draw", "SweepPlan", "parse_grid", "parse_range", "parse_monte_carlo", "make_plan",
           "DISTRIBUTIONS"]

DISTRIBUTIONS = ("normal", "uniform")
MAX_RUNS = 10_000_000


@dataclass(frozen=True)
class Axis:
    """One swept parameter ``name`` (element.parameter) and the values it takes, as text or numbers."""

    name: str
    values: tuple
    kind: str  # "grid" or "range"


@dataclass(frozen=True)
class Draw:
    """One parameter drawn at random: ``normal`` with relative standard deviation ``spread``, or
    ``uniform`` with relative half-width ``spread``."""

    name: str
    distribution: str
    spread: float


@dataclass(frozen=True)
class SweepPlan:
    """The runs of a sweep: ``table`` has one row per run (index ``run``), one column per parameter."""

    axes: tuple
    draws: tuple
    samples: int
    seed: int
    table: object  # pandas.DataFrame

    @property
    def parameters(self):
        return [a.name for a in self.axes] + [d.name for d in self.draws]

    @property
    def kind(self):
        """"grid" (axes only), "monte-carlo" (draws only) or "mixed"."""
        if self.axes and self.draws:
            return "mixed"
        return "grid" if self.axes else "monte-carlo"


def _split(option, text):
    name, sep, rest = text.partition("=")
    name = name.strip()
    element, dot, parameter = name.partition(".")
    if not sep or not dot or not element or not parameter or not rest.strip():
        raise UserError(f"{option} {text}: expected element.parameter=...")
    return name, rest.strip()


def parse_grid(text):
    """``element.param=v1,v2,...``: an :class:`Axis` of the values as written (converted per variable later)."""
    name, rest = _split("--grid", text)
    values = tuple(v.strip() for v in rest.split(","))
    if any(not v for v in values):
        raise UserError(f"--grid {text}: an empty value in the list")
    return Axis(name, values, "grid")


def parse_range(text):
    """``element.param=start:stop:count``: ``count`` evenly spaced values from start to stop inclusive."""
    name, rest = _split("--range", text)
    parts = rest.split(":")
    if len(parts) != 3:
        raise UserError(f"--range {text}: expected element.parameter=start:stop:count")
    try:
        start, stop = parse_real(parts[0].strip()), parse_real(parts[1].strip())
    except ValueError:
        raise UserError(f"--range {text}: start and stop must be finite numbers") from None
    try:
        count = parse_integer(parts[2].strip(), 1, MAX_RUNS)
    except ValueError:
        raise UserError(f"--range {text}: count must be a whole number from 1 to {MAX_RUNS}") from None
    values = np.linspace(start, stop, count) if count > 1 else np.array([start])
    return Axis(name, tuple(float(v) for v in values), "range")


def parse_monte_carlo(text):
    """``element.param=normal:rel_sd`` or ``element.param=uniform:rel_half_width``."""
    name, rest = _split("--monte-carlo", text)
    distribution, sep, spread_text = rest.partition(":")
    distribution = distribution.strip()
    if not sep or distribution not in DISTRIBUTIONS:
        raise UserError(f"--monte-carlo {text}: expected element.parameter=normal:rel_sd or "
                        "element.parameter=uniform:rel_half_width")
    try:
        spread = parse_real(spread_text.strip())
    except ValueError:
        spread = -1.0
    if not spread >= 0.0:
        raise UserError(f"--monte-carlo {text}: the relative spread must be a finite number >= 0 (0.1 for 10 %)")
    return Draw(name, distribution, spread)


def make_plan(axes, draws, samples, seed, convert, nominal):
    """The table of runs.

    Parameters
    ----------
    axes : sequence of Axis
    draws : sequence of Draw
    samples : int or None
        Number of Monte Carlo samples (needed with draws, refused without).
    seed : int
    convert : callable
        ``convert(name, text_or_number, option)`` -> the value for that FMU variable
        (UserError when it does not fit).
    nominal : callable
        ``nominal(name)`` -> the parameter's value without the sweep (a Real).
    """
    import pandas as pd

    axes, draws = tuple(axes), tuple(draws)
    if not axes and not draws:
        raise UserError("nothing to sweep: give --grid, --range or --monte-carlo")
    names = [a.name for a in axes] + [d.name for d in draws]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise UserError(f"{repeated[0]} is swept twice: give each parameter once")
    if draws and samples is None:
        raise UserError("--monte-carlo needs --samples N")
    if samples is not None and not draws:
        raise UserError("--samples is for --monte-carlo")
    if samples is not None and not 1 <= samples <= MAX_RUNS:
        raise UserError(f"--samples {samples}: must be from 1 to {MAX_RUNS}")
    if not 0 <= seed < 2**63:
        raise UserError(f"--seed {seed}: must be a whole number from 0 to 2^63 - 1")
    converted = [tuple(convert(a.name, v, f"--{a.kind}") for v in a.values) for a in axes]
    n_grid = int(np.prod([len(v) for v in converted])) if converted else 1
    n_draws = samples if draws else 1
    if n_grid * n_draws > MAX_RUNS:
        raise UserError(f"{n_grid * n_draws} runs is more than {MAX_RUNS}: sweep fewer values")
    columns = {}
    if converted:
        mesh = np.meshgrid(*[np.arange(len(v)) for v in converted], indexing="ij")
        for a, values, index in zip(axes, converted, mesh):
            picked = [values[i] for i in index.ravel()]
            columns[a.name] = np.repeat(np.array(picked, dtype=object), n_draws)
    if draws:
        rng = np.random.Generator(np.random.PCG64(seed))
        unit = rng.standard_normal((samples, len(draws)))  # one matrix: independent draws, in a fixed order
        uniform = rng.uniform(-1.0, 1.0, (samples, len(draws)))
        for j, d in enumerate(draws):
            base = float(nominal(d.name))
            factor = unit[:, j] if d.distribution == "normal" else uniform[:, j]
            values = [convert(d.name, float(v), "--monte-carlo") for v in base * (1.0 + d.spread * factor)]
            columns[d.name] = np.tile(np.array(values, dtype=object), n_grid)
    table = pd.DataFrame(columns)
    for name in table.columns:  # numbers, not objects: ints stay ints
        table[name] = pd.to_numeric(table[name])
    table.index.name = "run"
    return SweepPlan(axes, draws, samples or 0, seed, table)
