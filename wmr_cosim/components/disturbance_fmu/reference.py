"""Reference case of the disturbance FMU: eq. (20) over its switching times."""

from ..reference import ReferenceCase, default_core, sample_time


def reference_case():
    """Eq. (20) with the default parameters, 0 to 1000 s in steps of 5 s."""
    h, n = 5.0, 200
    d1, d2 = default_core("disturbance")
    # The value read after doStep(t_k, h) is d(t_k); the first row is d(t_0) after initialization.
    out_rows = [(0.0, d1(0.0), d2(0.0))]
    out_rows += [(sample_time(k + 1, h), d1(sample_time(k, h)), d2(sample_time(k, h))) for k in range(n)]
    return ReferenceCase("wmr_disturbance", 0.0, sample_time(n, h), h, None, (("d1", "d2"), out_rows))

