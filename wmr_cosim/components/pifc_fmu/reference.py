"""Reference case of the PI-FC FMU: reference steps with the nominal plant (2) in closed loop."""

from ...core.pifc import MODE_FUZZY, PIFuzzyController
from ...core.plant import lag_integrator_response
from ..reference import ReferenceCase, default_core, piecewise_inputs, piecewise_value, sample_time


def reference_case(mode=MODE_FUZZY):
    """The PI-FC (default parameters, C-1) on reference steps, y from the nominal plant (2) in closed loop.

    ``mode`` 1 gives the same case for the linear PI (17); the FMU's reference is the fuzzy one.
    """
    params = default_core("pifc", mode=mode)
    h, n = params.h, 300
    schedule = ((10, 1.0), (150, -0.5))  # r: step up at 1 s, down at 15 s (|e| passes B_e: saturation)
    controller = PIFuzzyController(params)
    y, rate = 0.0, 0.0
    samples = []
    out_rows = [(0.0, 0.0, 0.0, 0.0)]  # at rest after initialization: u_-1 = 0, e_-1 = 0
    for k in range(n + 1):
        samples.append(y)
        if k < n:
            u = controller.step(piecewise_value(schedule, k), y)
            out_rows.append((sample_time(k + 1, h), u, controller.r_f, controller.e))
            y, rate = lag_integrator_response(y, rate, params.k_p * u, params.T_sigma, h)  # (2), u held
    _, in_rows = piecewise_inputs(n, h, (schedule, ()), base=lambda k: (0.0, samples[k]))
    return ReferenceCase("wmr_pifc", 0.0, sample_time(n, h), h, (("r", "y"), in_rows), (("u", "r_f", "e"), out_rows))
