"""Slave of the disturbance FMU: forwards to :class:`wmr_cosim.core.disturbance.DisturbanceProfile`."""

from wmr_cosim.components.fmi2 import Fmi2Slave
from wmr_cosim.components.disturbance_fmu import interface


class WmrDisturbance(Fmi2Slave):
    MODEL_NAME = interface.MODEL_NAME
    VARIABLES = interface.VARIABLES
    STOP_TIME = interface.STOP_TIME
    description = interface.DESCRIPTION

    def initialize(self):
        self.profiles = interface.core_profiles(self.parameter_values())
        self._publish(self.start_time)

    def step(self, current_time, step_size):
        self._publish(current_time)

    def _publish(self, t):
        d1, d2 = self.profiles
        self.d1 = d1(t)
        self.d2 = d2(t)
