"""The system structure in memory: what an ``.ssd`` says, in the terms the orchestrator uses.

Only flat systems are modelled: one system of FMU components, connected output to input.
"""

from dataclasses import dataclass, field
from typing import Optional

__all__ = [
    "ParameterValue",
    "Connector",
    "Component",
    "Connection",
    "MasterSettings",
    "SystemStructure",
    "MASTER_ANNOTATION",
    "OSP_ANNOTATION",
    "OMS_ANNOTATION",
    "OMS_NAMESPACE",
    "SSP2_TYPES",
    "type_kind",
]

# Type names of SSP 2.0 (FMI 3.0's) -> the model's, which are SSP 1.0's (and FMI 2.0's).
SSP2_TYPES = {"Float64": "Real", "Int32": "Integer"}


def type_kind(name):
    """What the type ``name`` of FMI 2.0 or 3.0, SSP 1.0 or 2.0 holds, in SSP 1.0's (FMI 2.0's) words:
    ``Float64`` is a ``Real``, ``Int32`` an ``Integer``; the other names are their own."""
    return SSP2_TYPES.get(name, name)

# Annotation type carrying the orchestrator's settings (SSP 1.0 has no element for them).
MASTER_ANNOTATION = "org.wmr-cosim.master"
MASTER_NAMESPACE = "urn:wmr-cosim:ssp:master:1"
# The Open Simulation Platform's annotation, read by libcosim for its fixed step.
OSP_ANNOTATION = "com.opensimulationplatform"
OSP_NAMESPACE = "http://opensimulationplatform.com/SSP/OSPAnnotations"
# OpenModelica's (OMSimulator's command line builds a system only from it: a co-simulation one
# from oms:SimulationInformation/oms:FixedStepMaster on the ssd:System).
OMS_ANNOTATION = "org.openmodelica"
OMS_NAMESPACE = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"


@dataclass
class ParameterValue:
    """One entry of a parameter set: type is 'Real', 'Integer', 'Boolean' or 'String'."""

    name: str
    type: str
    value: object
    unit: Optional[str] = None


@dataclass
class Connector:
    """A connector of a component: kind is the SSP kind ('input', 'output', 'parameter', ...)."""

    name: str
    kind: str
    type: str = "Real"
    unit: Optional[str] = None


@dataclass
class Component:
    """An FMU component: ``source`` is the FMU's path relative to the SSD (e.g. 'resources/x.fmu').

    ``parameter_sets`` holds the parameter bindings in document order: a list of
    ``(name, [ParameterValue, ...], source)`` where ``source`` is the ``.ssv`` path
    relative to the SSD, or None for an inline binding.
    """

    name: str
    source: str
    connectors: list = field(default_factory=list)
    parameter_sets: list = field(default_factory=list)
    type: str = "application/x-fmu-sharedlibrary"
    description: Optional[str] = None

    def parameters(self):
        """All bound parameter values, later bindings overriding earlier ones: dict name -> ParameterValue."""
        values = {}
        for _, entries, _ in self.parameter_sets:
            for entry in entries:
                values[entry.name] = entry
        return values

    def connector(self, name):
        return next((c for c in self.connectors if c.name == name), None)


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    def __str__(self):
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass
class MasterSettings:
    """The orchestrator's settings carried in the ``org.wmr-cosim.master`` annotation (all optional)."""

    step_size: Optional[float] = None
    algorithm: Optional[str] = None  # a name in wmr_cosim.orchestrator.algorithms.ALGORITHMS
    order: Optional[list] = None  # element names, for Gauss-Seidel


@dataclass
class SystemStructure:
    """A flat SSP system: components, connections, default experiment and master settings."""

    name: str
    system_name: str
    components: list = field(default_factory=list)
    connections: list = field(default_factory=list)
    start_time: Optional[float] = None
    stop_time: Optional[float] = None
    master: MasterSettings = field(default_factory=MasterSettings)
    units: dict = field(default_factory=dict)  # unit name -> {base unit: exponent}
    description: Optional[str] = None
    # Of the SSD read ("1.0" or "2.0"; None for a structure made here): how the system was written,
    # not part of it (two structures that differ only here are equal).
    version: Optional[str] = field(default=None, compare=False)

    def component(self, name):
        return next((c for c in self.components if c.name == name), None)
