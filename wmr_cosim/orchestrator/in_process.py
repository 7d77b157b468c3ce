"""``--in-process``: the loop of Fig. 3 run by the core math alone, with a system's parameters.

The parameters come from the same place as in a co-simulation (the FMUs' start values,
the SSP's parameter bindings, ``--set``), the loop is :mod:`wmr_cosim.core.closed_loop`
and the results have the same columns.  It is the reference the co-simulation is checked
against, and a quick way to run the paper case without FMUs.
"""

import time

import numpy as np

from ..components.disturbance_fmu import interface as disturbance_interface
from ..components.pifc_fmu import interface as pifc_interface
from ..components.planner_fmu import interface as planner_interface
from ..components.plant_fmu import interface as plant_interface
from ..core.closed_loop import ClosedLoopSetup, simulate_closed_loop
from ..core.errors import UserError
from .master import RunResult

__all__ = ["fig3_roles", "in_process_setup", "simulate_in_process"]

# The wiring of Fig. 3, by role: (source role, output) -> (target role, input).
FIG3_LINKS = {
    (("plant", "x"), ("planner", "x")), (("plant", "y"), ("planner", "y")),
    (("plant", "theta"), ("planner", "theta")), (("planner", "v_r"), ("pifc_v", "r")),
    (("plant", "v"), ("pifc_v", "y")), (("planner", "theta_r"), ("pifc_theta", "r")),
    (("plant", "theta"), ("pifc_theta", "y")), (("pifc_v", "u"), ("plant", "u1")),
    (("pifc_theta", "u"), ("plant", "u2")), (("disturbance", "d1"), ("plant", "d1")),
    (("disturbance", "d2"), ("plant", "d2")),
}


def fig3_roles(system):
    """Map the roles of Fig. 3 (planner, pifc_v, pifc_theta, plant, disturbance) to element names."""
    by_model = {}
    for e in system.elements:
        by_model.setdefault(e.model_name, []).append(e.name)
    roles = {}
    for role, model in (("planner", "wmr_planner"), ("plant", "wmr_plant"), ("disturbance", "wmr_disturbance")):
        if len(by_model.get(model, [])) != 1:
            raise UserError(f"--in-process runs the loop of Fig. 3: it needs exactly one {model} element")
        roles[role] = by_model[model][0]
    feeds = {link.target: link.source for link in system.links}
    for role, plant_input in (("pifc_v", "u1"), ("pifc_theta", "u2")):
        source = feeds.get((roles["plant"], plant_input))
        if source is None or system.element(source[0]).model_name != "wmr_pifc":
            raise UserError(f"--in-process runs the loop of Fig. 3: {roles['plant']}.{plant_input} must be fed "
                            "by a wmr_pifc element")
        roles[role] = source[0]
    names = {v: k for k, v in roles.items()}
    actual = {((names.get(link.source[0]), link.source[1]), (names.get(link.target[0]), link.target[1]))
              for link in system.links}
    if actual != FIG3_LINKS:
        missing = sorted(f"{a[0]}.{a[1]} -> {b[0]}.{b[1]}" for a, b in FIG3_LINKS - actual)
        extra = sorted(f"{a[0]}.{a[1]} -> {b[0]}.{b[1]}" for a, b in actual - FIG3_LINKS)
        raise UserError("--in-process runs the loop of Fig. 3; this system is wired differently"
                        + (f" (missing {', '.join(missing)})" if missing else "")
                        + (f" (extra {', '.join(extra)})" if extra else ""))
    return roles


def _start(var):
    if var.type in ("Integer", "Enumeration"):
        return int(var.start)
    return float(var.start)


def _values(element):
    """Start values of the element's FMU, overridden by its bindings and --set."""
    values = {v.name: _start(v) for v in element.md.modelVariables if v.causality in ("parameter", "input")}
    values.update(element.parameters)
    return values


def in_process_setup(system, roles):
    """The core objects of Fig. 3 with the system's parameters: a :class:`ClosedLoopSetup`."""
    get = lambda role: _values(system.element(roles[role]))  # noqa: E731
    plant, state = plant_interface.core_objects(get("plant"))
    d1, d2 = disturbance_interface.core_profiles(get("disturbance"))
    return ClosedLoopSetup(
        plant=plant, initial_state=state, planner=planner_interface.core_parameters(get("planner")),
        pifc_v=pifc_interface.core_parameters(get("pifc_v")),
        pifc_theta=pifc_interface.core_parameters(get("pifc_theta")), d1=d1, d2=d2,
    )


def simulate_in_process(system, step_size, start_time, stop_time, algorithm):
    """Run Fig. 3 in one process; returns a RunResult with the co-simulation's columns."""
    roles = fig3_roles(system)
    setup = in_process_setup(system, roles)
    element_role = {v: k for k, v in roles.items()}
    t0 = time.perf_counter()
    times, signals = simulate_closed_loop(setup, stop_time, step_size, start_time=start_time, algorithm=algorithm)
    wall = time.perf_counter() - t0
    columns = [f"{e.name}.{o}" for e in system.elements for o in e.outputs]
    data = np.column_stack([np.asarray(signals[f"{element_role[c.split('.')[0]]}.{c.split('.', 1)[1]}"])
                            for c in columns])
    parameters = {e.name: {k: v for k, v in _values(e).items()
                           if e.variables[k].causality == "parameter"} for e in system.elements}
    return RunResult(
        times=np.asarray(times), columns=columns, data=data, parameters=parameters,
        models={e.name: e.model_name for e in system.elements},
        links=[(".".join(link.source), ".".join(link.target)) for link in system.links],
        algorithm=algorithm, order=[roles[r] for r in ("disturbance", "planner", "pifc_v", "pifc_theta", "plant")],
        step_size=step_size, wall_time_s=wall, unconnected=list(system.unconnected), warnings=list(system.warnings),
    )
