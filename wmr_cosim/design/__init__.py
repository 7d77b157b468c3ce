"""Controller design tools: the development steps, the Fig. 5 diagrams and the sensitivity models.

Built on the same core math as the FMUs (:mod:`wmr_cosim.core.eso_tuning`,
:mod:`wmr_cosim.core.reference_filter`, :mod:`wmr_cosim.core.fuzzy`).  The responses and
indices are computed with numpy (:mod:`.lti`: exact step responses of small state-space
models); python-control is imported only by the functions that return its objects (the
loops as transfer functions, the models as state space), and matplotlib only to draw.

* :mod:`.loops`: plant (2), PI (11), closed loop (13), open loop (14), filters (15), (16).
* :mod:`.tuning`: steps 3, 6 and 7 of section III as a calculator.
* :mod:`.fig5`: overshoot, settling times and phase margin versus beta (Fig. 5).
* :mod:`.sensitivity`: the closed loop (24) and its four sensitivity models (25), (26).
* :mod:`.lti`: exact step responses on a grid and between its samples, numpy only.
* :mod:`.output`: CSV and PNG files, written atomically (the figures: :mod:`wmr_cosim.figures.design`).

Everything public in these modules (their ``__all__``) is importable from here.
"""

from . import fig5, loops, sensitivity, tuning
from .fig5 import *  # noqa: F401,F403
from .loops import *  # noqa: F401,F403
from .sensitivity import *  # noqa: F401,F403
from .tuning import *  # noqa: F401,F403

__all__ = [*tuning.__all__, *loops.__all__, *fig5.__all__, *sensitivity.__all__]
