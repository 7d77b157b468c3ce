"""The components, listed once: each is the folder ``<name>_fmu`` with its declaration in ``component.py``.

Adding a component is adding its folder and its name to :data:`NAMES`; the builder, the
README tool, the SSP writer, the reference results and the in-process run take it from here.
"""

import importlib

from ..core.errors import UserError

__all__ = ["NAMES", "COMPONENTS", "component_of_model"]

NAMES = ("plant", "pifc", "planner", "disturbance", "is_positioning", "pedestrians")

# name -> its :class:`~.interface.Component`
COMPONENTS = {name: importlib.import_module(f"{__package__}.{name}_fmu.component").COMPONENT for name in NAMES}
_BY_MODEL = {c.model_name: c for c in COMPONENTS.values()}


def component_of_model(model_name, context):
    """The declared component whose FMU has model ``model_name``; refused by name otherwise."""
    component = _BY_MODEL.get(model_name)
    if component is None:
        raise UserError(f"{context}: model {model_name!r} is not a component of wmr-cosim "
                        f"(known: {', '.join(sorted(_BY_MODEL))})")
    return component
