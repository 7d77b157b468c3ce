"""Exact unit step responses of small continuous LTI systems, with numpy alone.

A system ``x' = A x + B u``, ``y = C x + D u`` after a unit step of ``u`` at t = 0 from
``x(0) = 0`` is the free motion of the augmented state ``z = (x, u)``::

    z' = M z,   M = [[A, B], [0, 0]],   z(0) = (0, ..., 0, 1),   y = [C, D] z,

so ``z(t) = exp(M t) z(0)`` exactly.  On a uniform grid ``t_k = k h`` this is
``z_k = E^k z_0`` with ``E = exp(M h)``: the recurrence python-control's ``forced_response``
steps through in a Python loop, computed here by doubling (``z_{m..2m-1} = E^m z_{0..m-1}``,
then ``E^{2m} = (E^m)^2``), log2(N) matrix products for N samples.  Between two samples,
``z(t_k + u h) = exp(u M h) z_k`` is the Taylor series of the exponential: with
``||M h|| <= 1/2`` its terms up to degree :data:`TAYLOR_DEGREE` leave ``0.5^21 / 21! ~ 1e-26``,
so a band crossing or a peak between samples is the root of a polynomial in u.

The exponential itself (:func:`expm`) is that Taylor series after scaling by a power of 2,
squared back.  Nothing here needs the poles to be distinct: the loops of the design tools have
repeated poles (a triple pole of (13) at beta = 9; the sensitivity models (25) repeat every pole
of (24)) where a sum of residues ``r_i e^{p_i t}`` loses all its digits.

scipy.linalg and python-control are not imported: their import alone would take a large
part of the second a design tool has (the tests compare every result with python-control).
"""

import math

import numpy as np

__all__ = ["TAYLOR_DEGREE", "controllable_form", "augmented", "balance", "expm", "step_samples", "Interval"]

TAYLOR_DEGREE = 20
_SCALED_NORM = 0.5  # ||X|| after scaling, below which the Taylor series is summed


def controllable_form(num, den):
    """``(A, B, C, D)`` of ``num(s) / den(s)`` (descending powers) in controllable canonical form.

    The realisation ``scipy.signal.tf2ss`` gives, and with it python-control's ``ss`` of a
    transfer function when slycot is absent: common factors of num and den are kept.
    """
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f") / den[0]
    den = den / den[0]
    n = len(den) - 1
    if len(num) > n + 1:
        raise ValueError("improper transfer function: the numerator has the higher degree")
    num = np.concatenate([np.zeros(n + 1 - len(num)), num])
    A = np.zeros((n, n))
    A[0] = -den[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = (num[1:] - num[0] * den[1:])[None, :]
    return A, B, C, np.array([[num[0]]])


def augmented(A, B, C, D):
    """``(M, z0, c)`` of a single-input system: the augmented matrix, initial state and output row.

    ``B`` is one column (shape (n,) or (n, 1)); ``C`` has one row per output (shape (n,) or
    (p, n)) and ``D`` one entry per output.  ``c`` has shape (p, n + 1).
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = np.ravel(B)
    z0 = np.zeros(n + 1)
    z0[n] = 1.0
    C = np.atleast_2d(np.asarray(C, dtype=float))
    c = np.hstack([C, np.reshape(np.asarray(D, dtype=float), (C.shape[0], 1))])
    return M, z0, c


def _taylor_terms(X):
    """``X^m / m!`` for m = 0..TAYLOR_DEGREE, stacked: shape (TAYLOR_DEGREE + 1, n, n)."""
    n = X.shape[0]
    terms = np.empty((TAYLOR_DEGREE + 1, n, n))
    terms[0] = np.eye(n)
    for m in range(1, TAYLOR_DEGREE + 1):
        terms[m] = terms[m - 1] @ X / m
    return terms


def _halvings(X):
    """How many times ``X`` is halved before ``||X||_1 <= 1/2``."""
    norm = float(np.max(np.sum(np.abs(X), axis=0))) if X.size else 0.0
    if not math.isfinite(norm):
        return 0
    return max(0, math.ceil(math.log2(norm / _SCALED_NORM))) if norm > _SCALED_NORM else 0


def balance(X):
    """Powers of 2 ``d`` for which ``X[i, j] d[j] / d[i]`` has rows and columns of like norms (Parlett-Reinsch).

    The states of the loops carry their physical units (x2 = x1', lambda = dx/dalpha, the input
    k_p / T_sigma), so the entries of A span many decades at extreme T_sigma and k_p, and the norm
    that sets the squarings of :func:`expm` is far above the poles.  Scaling the states by powers of
    2 is exact: ``exp(X) = D exp(D^-1 X D) D^-1``.  A state with an empty row (the input of the
    augmented matrix) is scaled to bring its column to the largest of the others.
    """
    X = np.abs(np.asarray(X, dtype=float))
    n = X.shape[0]
    if not np.all(np.isfinite(X)):
        return np.ones(n)
    B = (X - np.diag(np.diag(X))).tolist()  # plain floats: these matrices are 7 x 7 at most
    d = [1.0] * n
    for _ in range(40):
        changed = False
        for i in range(n):
            c = sum(B[k][i] for k in range(n))
            r = sum(B[i])
            if c == 0.0:
                continue
            if r == 0.0:  # an input: its column to the largest of the others
                target = max(sum(B[k][j] for k in range(n)) for j in range(n) if j != i) if n > 1 else 0.0
                f = 2.0 ** round(math.log2(target / c)) if target > 0.0 else 1.0
            else:
                f = 2.0 ** round(0.5 * math.log2(r / c))
                if not c * f + r / f < 0.95 * (c + r):
                    f = 1.0
            if f != 1.0:
                d[i] *= f
                for k in range(n):
                    B[k][i] *= f
                    B[i][k] /= f
                changed = r > 0.0 or changed
        if not changed:
            break
    return np.array(d)


def expm(X):
    """``exp(X)`` by scaling and squaring of the Taylor series, after :func:`balance` (small matrices)."""
    X = np.asarray(X, dtype=float)
    d = balance(X)
    return _expm_balanced(X * d[None, :] / d[:, None]) * d[:, None] / d[None, :]


def _expm_balanced(X):
    s = _halvings(X)
    E = _taylor_terms(X / 2.0**s).sum(axis=0)
    for _ in range(s):
        E = E @ E
    return E


def step_samples(M, z0, h, count, d=None):
    """The augmented states ``z(k h)``, k = 0..count-1: shape (count, n + 1) (``d``: :func:`balance` of M)."""
    d = balance(M) if d is None else d
    Mb = M * d[None, :] / d[:, None]  # in the balanced states z / d
    Z = np.empty((count, len(z0)))
    Z[0] = z0 / d
    power = _expm_balanced(Mb * h)  # E^m, m = 1, 2, 4, ...
    m = 1
    while m < count:
        k = min(m, count - m)
        np.matmul(Z[:k], power.T, out=Z[m:m + k])
        m *= 2
        if m < count:
            power = power @ power
    Z *= d
    return Z


class Interval:
    """The output row ``c`` of ``z(t) = exp(M (t - t_k)) z_k`` as polynomials between samples h apart.

    :meth:`pieces` cuts one sample interval into pieces on which ``||M w|| <= 1/2`` (w the
    width of a piece; one piece on the fine grids of the design tools) and gives each piece's
    polynomial in ``u`` in [0, 1], coefficients in ascending powers.
    """

    def __init__(self, M, c, h, d=None):
        self.h = float(h)
        self._d = balance(M) if d is None else d  # d: balance(M), when known
        Mb = M * self._d[None, :] / self._d[:, None]  # in the balanced states z / d
        self.count = 2 ** _halvings(Mb * self.h)
        self.width = self.h / self.count
        terms = _taylor_terms(Mb * self.width)
        self._rows = (np.asarray(c, dtype=float) * self._d) @ terms  # (K + 1, n): c D X^m / m!
        self._step = terms.sum(axis=0)  # exp(Mb w)

    def pieces(self, z):
        """``[(t_offset, coefficients), ...]`` of the interval that starts in the state ``z``."""
        z = z / self._d
        out = []
        for j in range(self.count):
            out.append((j * self.width, self._rows @ z))
            z = self._step @ z
        return out

    def crossing(self, z, level):
        """The time (from the start) where the output, on the other side of ``level`` at the start, reaches it."""
        pieces = self.pieces(z)
        for offset, a in pieces:
            lo, hi = _polyval(a, 0.0) - level, _polyval(a, 1.0) - level
            if lo == 0.0:
                return offset
            if (lo < 0.0) != (hi < 0.0) or hi == 0.0:
                return offset + self.width * _root(a, level, lo)
        return self.h  # rounding put the end sample on the wrong side: the crossing is at it

    def maximum(self, z):
        """``(time from the start, value)`` of the largest output on the interval."""
        pieces = self.pieces(z)
        best = (0.0, _polyval(pieces[0][1], 0.0))
        for offset, a in pieces:
            d = np.arange(1, len(a)) * a[1:]  # the derivative
            candidates = [1.0]
            if _polyval(d, 0.0) > 0.0 > _polyval(d, 1.0):
                candidates.append(_root(d, 0.0, _polyval(d, 0.0)))
            for u in candidates:
                value = _polyval(a, u)
                if value > best[1]:
                    best = (offset + self.width * u, value)
        return best


def _polyval(a, u):
    """Horner: ``sum a_m u^m``."""
    value = 0.0
    for coefficient in a[::-1]:
        value = value * u + coefficient
    return float(value)


def _root(a, level, value_at_0):
    """The root in [0, 1] of ``p(u) = level`` when ``p(0) - level`` and ``p(1) - level`` differ in sign:
    Newton's steps kept inside the bracket (bisection when one would leave it), to round-off."""
    d = np.arange(1, len(a)) * a[1:]
    lo, hi = 0.0, 1.0
    sign_lo = value_at_0 < 0.0
    f_lo, f_hi = value_at_0, _polyval(a, 1.0) - level
    u = lo - f_lo * (hi - lo) / (f_hi - f_lo)  # the secant: p is nearly linear on a fine grid
    for _ in range(100):
        f = _polyval(a, u) - level
        if f == 0.0:
            return u
        if (f < 0.0) == sign_lo:
            lo = u
        else:
            hi = u
        slope = _polyval(d, u)
        step = u - f / slope if slope != 0.0 else math.nan
        previous = u
        u = step if lo < step < hi else 0.5 * (lo + hi)
        if abs(u - previous) <= 4e-16 or hi - lo <= 4e-16:
            return u
    return u
