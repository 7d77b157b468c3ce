"""Systems of declared components as SSPs: one :class:`SystemDeclaration`, its structure, its archive.

A system names its elements (each a component of :mod:`wmr_cosim.components.registry`,
with a description and the parameter values it gives other than the component's start
values) and its connections.  Connectors are every input and output of each FMU, as its
component's declaration gives them; every parameter is bound, in the unit of its FMU
variable (so the binding names none), one ``.ssv`` per element at ``resources/<element>.ssv``.  Every ``.ssv``
holds a parameter set of the same name, :data:`PARAMETER_SET`: engines that treat set
names as alternative configurations (ecos applies only the set named at ``init``,
libcosim also has named sets) then find every binding under that one name.

Over FMI 2.0 FMUs a system is written as SSP 1.0, over FMI 3.0 FMUs as SSP 2.0 (``fmi=3``):
the same structure, with SSP 2.0's version and type names (:mod:`.ssp2`).
"""

import hashlib
import json
from dataclasses import dataclass, replace
from pathlib import Path

from ..components.build import FINGERPRINT_MEMBER, BuildResult, fingerprint_in, fmu_path
from ..components.interface import UNITS
from ..components.registry import COMPONENTS
from ..core.errors import UserError
from .model import Component, Connection, Connector, MasterSettings, ParameterValue, SystemStructure
from .common import SSP_VERSION
from .ssp2 import VERSION as SSP2_VERSION
from .ssp2 import writers
from .write import SSD_NAME, write_ssp

__all__ = ["PARAMETER_SET", "SystemDeclaration", "replicated", "system_structure", "write_system", "ssp_version"]

# The name of every element's parameter set: one configuration per archive.
PARAMETER_SET = "paper_case"
# The fingerprint covers this tag too: change it when the archives' layout changes.
_LAYOUT = "wmr-cosim system 2"


@dataclass(frozen=True)
class SystemDeclaration:
    """A system of declared components and the archive it is written to.

    ``elements``: element name -> (component name, description, {parameter: value} other
    than the component's start values), in the order of the SSD; ``connections``:
    (from element, output, to element, input).
    """

    ssp_name: str
    name: str
    system_name: str
    description: str
    elements: dict
    connections: tuple
    stop_time: float
    step_size: float
    algorithm: str = "gauss-seidel"


def replicated(system, prefixes, ssp_name, name):
    """``system`` once per prefix in one system: elements ``<prefix>_<element>``, each copy connected as
    the original and independent of the others (e.g. several robots of the paper case side by side)."""
    if len(set(prefixes)) != len(prefixes) or not prefixes:
        raise ValueError(f"the prefixes {prefixes!r} must be distinct, and at least one")
    elements = {f"{prefix}_{element}": spec for prefix in prefixes for element, spec in system.elements.items()}
    connections = tuple((f"{prefix}_{a}", x, f"{prefix}_{b}", y) for prefix in prefixes
                        for a, x, b, y in system.connections)
    return replace(system, ssp_name=ssp_name, name=name, system_name=name, elements=elements,
                   connections=connections,
                   description=f"{system.description}, {len(prefixes)} times ({', '.join(prefixes)})")


def _parameter_values(fmu_type, changes):
    """Typed :class:`ParameterValue` entries of every parameter, the type from the declaration.

    A Real carries no unit: it is in the FMU variable's (an SSP binding without a unit is in the
    unit of the variable), and a unit only repeating it gains nothing (OMSimulator 3.0's Python API
    refuses any unit on an SSP 2.0 ``ssv:Float64``: "Unit can only be set for Real values").
    """
    component = COMPONENTS[fmu_type]
    variables = {v.name: v for v in component.variables}
    for name in changes:
        if name not in variables or variables[name].causality != "parameter":
            raise ValueError(f"{fmu_type}.{name} is not a parameter of the FMU")
    entries = []
    for name, value in {**component.parameter_defaults(), **changes}.items():
        variable = variables[name]
        if variable.type == "Integer":
            entries.append(ParameterValue(name, "Integer", int(value)))
        else:
            entries.append(ParameterValue(name, "Real", float(value)))
    return entries


def _source(fmu_type):
    return f"resources/{fmu_path('.', fmu_type).name}"


def system_structure(system):
    """The :class:`SystemStructure` of ``system`` (a :class:`SystemDeclaration`).

    Elements and connections in the declaration's order; each element binds one parameter
    set named :data:`PARAMETER_SET`, by reference to ``resources/<element>.ssv``.
    """
    components = []
    for element, (fmu_type, description, changes) in system.elements.items():
        connectors = [Connector(v.name, v.causality, "Real", v.unit) for v in COMPONENTS[fmu_type].variables
                      if v.causality in ("input", "output")]
        entries = _parameter_values(fmu_type, changes)
        components.append(Component(element, _source(fmu_type), connectors=connectors,
                                    parameter_sets=[(PARAMETER_SET, entries, f"resources/{element}.ssv")],
                                    description=description))
    used = {c.unit for component in components for c in component.connectors}
    used |= {e.unit for component in components for _, entries, _ in component.parameter_sets for e in entries
             if e.unit is not None}
    return SystemStructure(
        name=system.name,
        system_name=system.system_name,
        description=system.description,
        components=components,
        connections=[Connection(*c) for c in system.connections],
        start_time=0.0,
        stop_time=system.stop_time,
        master=MasterSettings(step_size=system.step_size, algorithm=system.algorithm),
        units={name: dict(UNITS[name]) for name in UNITS if name in used},
    )


def ssp_version(fmi):
    """The SSP version of a system over FMI ``fmi`` FMUs: 1.0 over FMI 2.0, 2.0 over FMI 3.0."""
    return SSP2_VERSION if fmi == 3 else SSP_VERSION


def _fingerprint(structure, fmus, version=SSP_VERSION):
    """SHA-256 over the SSD, the SSVs and the FMUs' bytes (member names included)."""
    ssd_bytes, ssv_bytes = writers(version)
    digest = hashlib.sha256(_LAYOUT.encode() + b"\0")
    parts = [(SSD_NAME, ssd_bytes(structure))]
    parts += [(source, ssv_bytes(name, entries, structure.units))
              for component in structure.components for name, entries, source in component.parameter_sets]
    parts += [(member, Path(path).read_bytes()) for member, path in sorted(fmus.items())]
    for member, data in parts:
        digest.update(member.encode() + b"\0" + data + b"\0")
    return digest.hexdigest()


def write_system(system, out_dir, force=False, fmi=2):
    """Write ``out_dir/<system.ssp_name>`` holding the FMUs built in ``out_dir``, unless up to date.

    ``fmi`` is the FMI version of those FMUs: 2, an SSP 1.0 archive; 3, an SSP 2.0 one.

    Parameters
    ----------
    system : SystemDeclaration
    out_dir : str or os.PathLike
        Where :func:`wmr_cosim.components.build.build_all` wrote the FMUs.
    force : bool, optional
        Write the archive even when the one on disk has identical content.

    Returns
    -------
    BuildResult
        ``built`` is False when the existing archive was made from the same SSD, SSVs and FMUs.

    Raises
    ------
    UserError
        If one of the FMUs is not in ``out_dir``.
    """
    out_dir = Path(out_dir)
    fmus = {}
    for fmu_type in sorted({fmu_type for fmu_type, _, _ in system.elements.values()}):
        fmu = fmu_path(out_dir, fmu_type)
        if not fmu.is_file():
            raise UserError(f"{fmu}: no such FMU; build the FMUs first (wmr-cosim build)")
        fmus[_source(fmu_type)] = fmu
    structure = system_structure(system)
    target = out_dir / system.ssp_name
    version = ssp_version(fmi)
    fingerprint = _fingerprint(structure, fmus, version)
    if not force and target.is_file() and fingerprint_in(target) == fingerprint:
        return BuildResult(target, built=False)
    stamp = (json.dumps({"fingerprint": fingerprint}) + "\n").encode()
    write_ssp(structure, target, {**fmus, FINGERPRINT_MEMBER: stamp}, version)
    return BuildResult(target, built=True)
