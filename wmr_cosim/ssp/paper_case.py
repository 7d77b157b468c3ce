"""The system of Fig. 3 as an SSP: five elements of four FMU types, with the values of the paper case.

Connectors are every input and output of each FMU, as its interface table declares them;
parameter values come from :mod:`wmr_cosim.core.paper_case` (docs/cosimulation.md), each with
the unit of its FMU variable, one ``.ssv`` per element at ``resources/<element>.ssv``.
Every ``.ssv`` holds a parameter set of the same name, :data:`PARAMETER_SET`: engines
that treat set names as alternative configurations (ecos applies only the set named at
``init``, libcosim also has named sets) then find every binding under that one name.
The default experiment is the paper's, t in [0, 1200] s, stepped at the sampling
period h = 0.1 s with Gauss-Seidel (the orchestrator derives the order from the
connections: planner, controllers, plant).
"""

import hashlib
import json
from pathlib import Path

from ..components.build import FINGERPRINT_MEMBER, BuildResult, fingerprint_in, fmu_path
from ..components.disturbance_fmu import interface as disturbance_interface
from ..components.interface import UNITS
from ..components.pifc_fmu import interface as pifc_interface
from ..components.planner_fmu import interface as planner_interface
from ..components.plant_fmu import interface as plant_interface
from ..core import paper_case
from ..core.errors import UserError
from ..core.pifc import MODE_FUZZY
from ..core.planner import INCREMENT_BACKWARD
from .model import Component, Connection, Connector, MasterSettings, ParameterValue, SystemStructure
from .write import SSD_NAME, ssd_bytes, ssv_bytes, write_ssp

__all__ = ["SSP_NAME", "PARAMETER_SET", "ELEMENTS", "CONNECTIONS", "paper_case_structure", "write_paper_case"]

SSP_NAME = "paper_case.ssp"
# The name of every element's parameter set: one configuration, the paper case.
PARAMETER_SET = "paper_case"
# The fingerprint covers this tag too: change it when the archive's layout changes.
_LAYOUT = "wmr-cosim paper_case.ssp 2"

_INTERFACES = {
    "planner": planner_interface,
    "pifc": pifc_interface,
    "plant": plant_interface,
    "disturbance": disturbance_interface,
}

# Element name -> (FMU type, description), in the order of the SSD.
ELEMENTS = {
    "planner": ("planner", "potential-field reference trajectory (10) and outer loop (3)-(6)"),
    "pifc_v": ("pifc", "C-1: PI-fuzzy controller with reference filter, velocity loop"),
    "pifc_theta": ("pifc", "C-2: PI-fuzzy controller with reference filter, angle loop"),
    "plant": ("plant", "wheeled mobile robot, model (1)"),
    "disturbance": ("disturbance", "disturbance inputs d1, d2 (20)"),
}

# The signal flow of Fig. 3: (from element, output, to element, input).
CONNECTIONS = (
    ("plant", "x", "planner", "x"),
    ("plant", "y", "planner", "y"),
    ("plant", "theta", "planner", "theta"),
    ("planner", "v_r", "pifc_v", "r"),
    ("plant", "v", "pifc_v", "y"),
    ("planner", "theta_r", "pifc_theta", "r"),
    ("plant", "theta", "pifc_theta", "y"),
    ("pifc_v", "u", "plant", "u1"),
    ("pifc_theta", "u", "plant", "u2"),
    ("disturbance", "d1", "plant", "d1"),
    ("disturbance", "d2", "plant", "d2"),
)


def _planner_values():
    values = {
        "x_start": paper_case.START[0], "y_start": paper_case.START[1],
        "x_goal": paper_case.GOAL.x, "y_goal": paper_case.GOAL.y, "q_goal": paper_case.GOAL.q,
        "speed": paper_case.SPEED, "eps_x": paper_case.EPS, "eps_y": paper_case.EPS, "h": paper_case.H,
        "max_tracking_error": paper_case.MAX_TRACKING_ERROR,
        "increment": INCREMENT_BACKWARD, "n_obstacles": len(paper_case.OBSTACLES),
    }
    for j, obstacle in enumerate(paper_case.OBSTACLES, start=1):
        values.update({f"obs{j}_x": obstacle.x, f"obs{j}_y": obstacle.y, f"obs{j}_q": obstacle.q})
    return values


def _pifc_values(B_e):
    return {
        "beta": paper_case.BETA, "T_sigma": paper_case.T_SIGMA, "k_p": paper_case.K_P, "h": paper_case.H,
        "B_e": B_e, "m": paper_case.M, "n": paper_case.N, "p": paper_case.P,
        "mode": MODE_FUZZY, "ref_filter": paper_case.REF_FILTER,
    }


def _plant_values():
    return {
        "k_p1": paper_case.K_P, "k_p2": paper_case.K_P,
        "T_sigma1": paper_case.T_SIGMA, "T_sigma2": paper_case.T_SIGMA,
        "x0": paper_case.START[0], "y0": paper_case.START[1], "theta0": paper_case.initial_heading(),
        "v0": 0.0, "a_v0": 0.0, "omega0": 0.0,  # the robot starts at rest (docs/cosimulation.md)
    }


def _disturbance_values():
    values = {"delta1": paper_case.DELTA1, "delta2": paper_case.DELTA2,
              "n_steps": len(paper_case.SWITCHING_TIMES)}
    for j, (t_j, w_j) in enumerate(zip(paper_case.SWITCHING_TIMES, paper_case.STEP_WEIGHTS), start=1):
        values.update({f"t_{j}": t_j, f"w_{j}": w_j})
    return values


# Element -> its parameter values in the paper case (name -> value).
_VALUES = {
    "planner": _planner_values,
    "pifc_v": lambda: _pifc_values(paper_case.B_E1),
    "pifc_theta": lambda: _pifc_values(paper_case.B_E2),
    "plant": _plant_values,
    "disturbance": _disturbance_values,
}


def _parameter_values(fmu_type, values):
    """Typed :class:`ParameterValue` entries, type and unit taken from the FMU's interface table."""
    variables = {v.name: v for v in _INTERFACES[fmu_type].VARIABLES}
    entries = []
    for name, value in values.items():
        variable = variables.get(name)
        if variable is None or variable.causality != "parameter":
            raise ValueError(f"{fmu_type}.{name} is not a parameter of the FMU")
        if variable.type == "Integer":
            entries.append(ParameterValue(name, "Integer", int(value)))
        else:
            entries.append(ParameterValue(name, "Real", float(value), variable.unit))
    return entries


def _source(fmu_type):
    return f"resources/{fmu_path('.', fmu_type).name}"


def paper_case_structure():
    """The :class:`SystemStructure` of Fig. 3 with the values of the paper case (docs/cosimulation.md).

    Elements in the order of :data:`ELEMENTS`, connections in the order of :data:`CONNECTIONS`;
    each element binds one parameter set named :data:`PARAMETER_SET`, by reference to
    ``resources/<element>.ssv``.
    """
    components = []
    for element, (fmu_type, description) in ELEMENTS.items():
        connectors = [Connector(v.name, v.causality, "Real", v.unit) for v in _INTERFACES[fmu_type].VARIABLES
                      if v.causality in ("input", "output")]
        entries = _parameter_values(fmu_type, _VALUES[element]())
        components.append(Component(element, _source(fmu_type), connectors=connectors,
                                    parameter_sets=[(PARAMETER_SET, entries, f"resources/{element}.ssv")],
                                    description=description))
    used = {c.unit for component in components for c in component.connectors}
    used |= {e.unit for component in components for _, entries, _ in component.parameter_sets for e in entries
             if e.unit is not None}
    return SystemStructure(
        name="paper_case",
        system_name="wmr_tracking",
        description="PI-fuzzy tracking control of a wheeled mobile robot (Fig. 3 of the paper)",
        components=components,
        connections=[Connection(*c) for c in CONNECTIONS],
        start_time=0.0,
        stop_time=paper_case.STOP_TIME,
        master=MasterSettings(step_size=paper_case.H, algorithm="gauss-seidel"),
        units={name: dict(UNITS[name]) for name in UNITS if name in used},
    )


def _fingerprint(structure, fmus):
    """SHA-256 over the SSD, the SSVs and the FMUs' bytes (member names included)."""
    digest = hashlib.sha256(_LAYOUT.encode() + b"\0")
    parts = [(SSD_NAME, ssd_bytes(structure))]
    parts += [(source, ssv_bytes(name, entries, structure.units))
              for component in structure.components for name, entries, source in component.parameter_sets]
    parts += [(member, Path(path).read_bytes()) for member, path in sorted(fmus.items())]
    for member, data in parts:
        digest.update(member.encode() + b"\0" + data + b"\0")
    return digest.hexdigest()


def write_paper_case(out_dir, force=False):
    """Write ``out_dir/paper_case.ssp`` holding the four FMUs built in ``out_dir``, unless up to date.

    Parameters
    ----------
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
    for fmu_type in _INTERFACES:
        fmu = fmu_path(out_dir, fmu_type)
        if not fmu.is_file():
            raise UserError(f"{fmu}: no such FMU; build the FMUs first (wmr-cosim build)")
        fmus[_source(fmu_type)] = fmu
    structure = paper_case_structure()
    target = out_dir / SSP_NAME
    fingerprint = _fingerprint(structure, fmus)
    if not force and target.is_file() and fingerprint_in(target) == fingerprint:
        return BuildResult(target, built=False)
    stamp = (json.dumps({"fingerprint": fingerprint}) + "\n").encode()
    write_ssp(structure, target, {**fmus, FINGERPRINT_MEMBER: stamp})
    return BuildResult(target, built=True)
