"""The master algorithms by name: what each one does in a macro step, and the loop that does it.

:data:`ALGORITHMS` is the one list of them: the SSP reader and writer accept the names
in it for the master annotation, ``wmr-cosim run --algorithm`` offers them, and
:class:`~wmr_cosim.orchestrator.master.Execution` steps with the loop it names.

A loop works on the phase plans the master prepared once (:class:`Plans`: per element
its :class:`Inputs`, :class:`Step` and :class:`Outputs`) and on the run's
:class:`LoopState`; it makes macro steps ``k0`` to ``k1 - 1``, copying the outputs of
each into the result array, and raises :class:`Stopped` once a stop is requested.
Nothing is allocated and nothing looked up by name.

This module imports no FMI library: the SSP reader and the command line use the table
without loading one.
"""

from dataclasses import dataclass
from typing import Callable, NamedTuple

__all__ = ["Algorithm", "ALGORITHMS", "DEFAULT_ALGORITHM", "Inputs", "Step", "Outputs", "Plans", "LoopState",
           "Stopped"]


class Inputs(NamedTuple):
    """How one element's connected inputs are set: ``buf[i] = values[j]`` for ``(i, j)`` in ``gather``, then
    ``set_real(comp, vr, n, buf)`` (nothing when ``n`` is 0)."""

    set_real: object
    comp: object
    vr: object
    n: int
    buf: object
    gather: tuple
    slave: object


class Step(NamedTuple):
    """How one element steps: ``do_step(comp, t, h, 1)``."""

    do_step: object
    comp: object
    slave: object


class Outputs(NamedTuple):
    """How one element's outputs reach ``values``: ``get_real(comp, vr, n, ptr)``, ``ptr`` its slice of ``values``."""

    get_real: object
    comp: object
    vr: object
    n: int
    ptr: object
    slave: object


class Plans(NamedTuple):
    """The phase plans of all elements, in stepping order."""

    elements: tuple  # per element (Inputs, Step, Outputs); one element's three share its comp and slave
    inputs: tuple  # the Inputs of the elements that have connected inputs
    steps: tuple  # every Step
    outputs: tuple  # every Outputs


class LoopState(NamedTuple):
    """What a loop keeps in local variables, besides the plans."""

    values: object  # the flat ctypes array of all Real outputs
    t0: float
    h: float
    memmove: Callable
    row: int  # bytes of one result row's outputs
    stride: int  # bytes from one result row to the next (the table's time column is between)
    src: int  # address of values
    dst: int  # address of row 0's first output in the result table
    check: Callable  # check(k, slave, call, status) for a status other than OK
    stopped: Callable  # whether a stop is requested


class Stopped(Exception):
    """A stop request was seen after ``steps`` macro steps."""

    def __init__(self, steps):
        self.steps = steps


def gauss_seidel(plans, loop, k0, k1):
    values, t0, h, memmove, row, stride, src, dst, check, stopped = loop
    elements = plans.elements
    for k in range(k0, k1):
        t = t0 + k * h
        for (set_real, _, in_vr, n_in, buf, gather, _), (do_step, comp, slave), (get_real, _, out_vr, n_out, ptr, _) \
                in elements:
            if n_in:
                for i, j in gather:
                    buf[i] = values[j]
                status = set_real(comp, in_vr, n_in, buf)
                if status:
                    check(k, slave, "fmi2SetReal", status)
            status = do_step(comp, t, h, 1)
            if status:
                check(k, slave, "fmi2DoStep", status)
            status = get_real(comp, out_vr, n_out, ptr)
            if status:
                check(k, slave, "fmi2GetReal", status)
        memmove(dst + (k + 1) * stride, src, row)
        if stopped():
            raise Stopped(k + 1)


def jacobi(plans, loop, k0, k1):
    values, t0, h, memmove, row, stride, src, dst, check, stopped = loop
    all_inputs, steps, all_outputs = plans.inputs, plans.steps, plans.outputs
    for k in range(k0, k1):
        t = t0 + k * h
        # Every element reads its inputs before any element steps: the previous step's outputs.
        for set_real, comp, vr, n, buf, gather, slave in all_inputs:
            for i, j in gather:
                buf[i] = values[j]
            status = set_real(comp, vr, n, buf)
            if status:
                check(k, slave, "fmi2SetReal", status)
        for do_step, comp, slave in steps:
            status = do_step(comp, t, h, 1)
            if status:
                check(k, slave, "fmi2DoStep", status)
        for get_real, comp, vr, n, ptr, slave in all_outputs:
            status = get_real(comp, vr, n, ptr)
            if status:
                check(k, slave, "fmi2GetReal", status)
        memmove(dst + (k + 1) * stride, src, row)
        if stopped():
            raise Stopped(k + 1)


@dataclass(frozen=True)
class Algorithm:
    """A master algorithm: its ``loop(plans, loop_state, k0, k1)``, what it does, whether the stepping order matters."""

    loop: Callable
    description: str
    ordered: bool


ALGORITHMS = {
    "gauss-seidel": Algorithm(gauss_seidel, "elements step in order, each after reading the outputs its "
                              "predecessors produced in this macro step", ordered=True),
    "jacobi": Algorithm(jacobi, "every element reads its inputs before any steps: the outputs of the previous "
                        "macro step", ordered=False),
}
DEFAULT_ALGORITHM = "gauss-seidel"

