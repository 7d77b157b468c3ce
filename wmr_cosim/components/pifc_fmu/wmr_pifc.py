"""Slave of the PI-FC FMU: forwards to :class:`wmr_cosim.core.pifc.PIFuzzyController`."""

from wmr_cosim.components.fmi2 import Fmi2Slave
from wmr_cosim.components.pifc_fmu import interface
from wmr_cosim.core.pifc import PIFuzzyController


class WmrPifc(Fmi2Slave):
    MODEL_NAME = interface.MODEL_NAME
    VARIABLES = interface.VARIABLES
    description = interface.DESCRIPTION

    def calculated_parameters(self):
        return interface.calculated(interface.core_parameters(self.parameter_values()))

    def initialize(self):
        params = interface.core_parameters(self.parameter_values())
        self.controller = PIFuzzyController(params)
        self.h = params.h
        self.u = self.r_f = self.e = 0.0  # at rest: u_{-1} = 0, e_{-1} = 0

    def step(self, current_time, step_size):
        self.require_sampling_period(step_size, self.h)
        c = self.controller
        self.u = c.step(self.r, self.y)
        self.r_f = c.r_f
        self.e = c.e
