"""``--in-process``: a system run from the core math alone, every element a block of its declared component.

The parameters come from the same place as in a co-simulation (the FMUs' start values,
the SSP's parameter bindings, ``--set``); each element's block is the one its FMU wraps
(:class:`wmr_cosim.components.interface.Block`), stepped in the same order with the same
algorithm as the master steps the FMUs, and the results have the same columns.  It runs
any system whose elements are components of :mod:`wmr_cosim.components.registry`, and is
the reference the co-simulation is checked against (for the paper case it equals
:func:`wmr_cosim.core.closed_loop.simulate_closed_loop` to the bit).
"""

import time

import numpy as np

from ..components.interface import StepRefused, samples_in_step
from ..components.registry import component_of_model
from ..core.errors import UserError
from .master import RunResult

__all__ = ["simulate_in_process"]


class _Plan:
    """One element in the loop: its block, where its inputs come from and where its outputs go."""

    def __init__(self, name, component, values):
        self.name = name
        self.component = component
        self.values = values
        self.block = None
        self.sources = ()  # per input: index in the output row, or None (its start value, held)
        self.first = 0  # index of its first output in the output row


def _plans(system):
    plans = []
    for e in system.elements:
        component = component_of_model(e.model_name, f"--in-process: element {e.name}")
        plans.append(_Plan(e.name, component, e.values()))
    index, first = {}, 0
    for plan in plans:
        plan.first = first
        for k, output in enumerate(plan.component.outputs):
            index[(plan.name, output)] = first + k
        first += len(plan.component.outputs)
    feeds = {link.target: link.source for link in system.links}
    for plan in plans:
        plan.sources = tuple(index.get(feeds[(plan.name, i)]) if (plan.name, i) in feeds else None
                             for i in plan.component.inputs)
    return plans, first


def _parameters(plan):
    """Every parameter of the element and its calculated parameters, as the master reads them from the FMU
    (the same block's ``calculated``), in the order of the component's variables."""
    given = {n: plan.values[n] for n in plan.component.names("parameter")}
    values = {**given, **{n: float(v) for n, v in plan.component.block.calculated(given).items()}}
    return {v.name: values[v.name] for v in plan.component.variables if v.name in values}


def _initialize(plans, ordered, n_outputs, start_time, stop_time):
    """The blocks, made as the master initializes the FMUs: outputs the parameters fix reach their inputs
    first; then, in stepping order, each block is made from the inputs the blocks before it show."""
    row = [0.0] * n_outputs
    for plan in plans:
        parameters = {n: plan.values[n] for n in plan.component.names("parameter")}
        shown = plan.component.block.preview(parameters)
        for k, output in enumerate(plan.component.outputs):
            row[plan.first + k] = shown.get(output, 0.0)
    for plan in ordered:
        for name, source in zip(plan.component.inputs, plan.sources):
            if source is not None:
                plan.values[name] = row[source]
        try:
            plan.block = plan.component.block(plan.values, start_time)
            plan.block.expect(start_time, stop_time)
        except UserError as e:  # the core refuses a parameter value, by name
            raise UserError(f"{plan.name}: {e}") from None
        row[plan.first:plan.first + len(plan.component.outputs)] = plan.block.outputs()
    return row


def _check_steps(plans, step_size):
    """A sampled block takes only whole multiples of its sampling period: refuse any other step first."""
    for plan in plans:
        if plan.block.sampling_period is not None:
            try:
                samples_in_step(step_size, plan.block.sampling_period)
            except StepRefused as e:
                raise UserError(f"{plan.name}: {e}") from None


def simulate_in_process(system, step_size, start_time, stop_time, algorithm, order):
    """Run ``system`` in one process from its components' blocks; returns a RunResult like the master's.

    ``algorithm`` is 'gauss-seidel' (elements in ``order``, each on the outputs of those before
    it in the same macro step) or 'jacobi' (every element on the outputs of the previous one).
    """
    plans, n_outputs = _plans(system)
    by_name = {plan.name: plan for plan in plans}
    ordered = [by_name[name] for name in order]
    row = _initialize(plans, ordered, n_outputs, start_time, stop_time)
    _check_steps(plans, step_size)
    n_steps = int(round((stop_time - start_time) / step_size))
    rows = [tuple(row)]
    jacobi = algorithm == "jacobi"
    steps = [(plan.block.step, plan.sources, tuple(plan.values[i] for i in plan.component.inputs), plan.first,
              plan.first + len(plan.component.outputs)) for plan in ordered]
    t0 = time.perf_counter()
    for k in range(n_steps):
        t = start_time + k * step_size
        read = tuple(row) if jacobi else row
        for step, sources, held, first, last in steps:
            inputs = tuple(held[j] if s is None else read[s] for j, s in enumerate(sources))
            row[first:last] = step(t, step_size, inputs)
        rows.append(tuple(row))
    wall = time.perf_counter() - t0
    columns = [f"{e.name}.{o}" for e in system.elements for o in e.outputs]
    position = {f"{plan.name}.{o}": plan.first + k for plan in plans for k, o in enumerate(plan.component.outputs)}
    parameters = {plan.name: _parameters(plan) for plan in plans}
    return RunResult.from_columns(
        times=start_time + step_size * np.arange(n_steps + 1),
        data=np.asarray(rows, dtype=float)[:, [position[c] for c in columns]], columns=columns,
        parameters=parameters, models={e.name: e.model_name for e in system.elements},
        links=[(".".join(link.source), ".".join(link.target)) for link in system.links],
        algorithm=algorithm, order=list(order), step_size=step_size, wall_time_s=wall,
        unconnected=list(system.unconnected), warnings=list(system.warnings),
    )
