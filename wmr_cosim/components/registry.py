"""The components, listed once: each is the folder ``<name>_fmu`` with its declaration in ``component.py``.

Adding a component is adding its folder and its name to :data:`NAMES`; the builder, the
README tool, the SSP writer, the reference results and the in-process run take it from here.
"""

import importlib
from collections.abc import Mapping

from ..core.errors import UserError

__all__ = ["NAMES", "COMPONENTS", "find_component", "component_of_model"]

NAMES = ("plant", "pifc", "planner", "disturbance", "is_positioning", "pedestrians")

class _Registry(Mapping):
    """name -> its :class:`~.interface.Component`, in the order of :data:`NAMES`; each declaration is
    imported when first asked for (a run of foreign FMUs, or of a few of ours, imports no other)."""

    def __init__(self, names):
        self._names = names
        self._loaded = {}

    def __getitem__(self, name):
        component = self._loaded.get(name)
        if component is None:
            if name not in self._names:
                raise KeyError(name)
            component = self._loaded[name] = importlib.import_module(f"{__package__}.{name}_fmu.component").COMPONENT
        return component

    def __iter__(self):
        return iter(self._names)

    def __len__(self):
        return len(self._names)


COMPONENTS = _Registry(NAMES)


def find_component(model_name):
    """The declared component whose FMU has model ``model_name``, or None."""
    name = model_name[len("wmr_"):] if model_name.startswith("wmr_") else None
    return COMPONENTS[name] if name in NAMES else None


def component_of_model(model_name, context):
    """The declared component whose FMU has model ``model_name``; refused by name otherwise."""
    component = find_component(model_name)
    if component is None:
        known = ", ".join(sorted(f"wmr_{name}" for name in NAMES))
        raise UserError(f"{context}: model {model_name!r} is not a component of wmr-cosim (known: {known})")
    return component
