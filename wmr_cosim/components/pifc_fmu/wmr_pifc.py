"""Slave of the PI-FC FMU: forwards to :class:`wmr_cosim.core.pifc.PIFuzzyController`."""

from wmr_cosim.components.fmi2 import Fmi2Slave
from wmr_cosim.components.pifc_fmu import interface
from wmr_cosim.core.pifc import PIFuzzyController


class WmrPifc(Fmi2Slave):
    MODEL_NAME = interface.MODEL_NAME
    VARIABLES = interface.VARIABLES
    STOP_TIME = interface.STOP_TIME
    description = interface.DESCRIPTION

    def calculated_parameters(self):
        return interface.calculated(interface.core_parameters(self.parameter_values()))

    def initialize(self):
        params = interface.core_parameters(self.parameter_values())
        self.controller = PIFuzzyController(params)
        self.sampling_period(params.h)
        self.u = self.r_f = self.e = 0.0  # at rest: u_{-1} = 0, e_{-1} = 0

    def step(self, current_time, step_size):
        c = self.controller
        # A step of N h is N samples with the inputs held; samples_in_step refuses other steps.
        if not abs(step_size - self.h) <= self.one_sample_tolerance:
            for _ in range(self.samples_in_step(step_size, self.h) - 1):
                c.step(self.r, self.y)
        self.u = c.step(self.r, self.y)
        self.r_f = c.r_f
        self.e = c.e

    def core_state(self):
        return self.controller.get_state()

    def restore_core_state(self, state):
        self.controller.set_state(state)
