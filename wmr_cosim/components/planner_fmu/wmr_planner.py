"""Slave of the planner FMU: forwards to :class:`wmr_cosim.core.planner.OuterLoop`."""

from wmr_cosim.components.fmi2 import Fmi2Slave
from wmr_cosim.components.planner_fmu import interface
from wmr_cosim.core.planner import OuterLoop


class WmrPlanner(Fmi2Slave):
    MODEL_NAME = interface.MODEL_NAME
    VARIABLES = interface.VARIABLES
    STOP_TIME = interface.STOP_TIME
    description = interface.DESCRIPTION

    def parameters_changed(self):
        self.x_r = float(self.x_start)
        self.y_r = float(self.y_start)

    def initialize(self):
        params = interface.core_parameters(self.parameter_values())
        self.loop = OuterLoop(params)
        self.loop.precompute()  # off-line, as in the paper; the stepping loop only reads it
        self.loop.initialize(self.x, self.y, self.theta)
        self.sampling_period(params.h)
        self._publish()

    def step(self, current_time, step_size):
        # A step of N h is N samples with the inputs held; samples_in_step refuses other steps.
        if not abs(step_size - self.h) <= self.one_sample_tolerance:
            h = self.h
            n = self.samples_in_step(step_size, h)
            for i in range(n - 1):
                self.loop.step(current_time + i * h, self.x, self.y, self.theta)
            current_time += (n - 1) * h
        self.x_r, self.y_r, self.v_r, self.theta_r, self.e_x, self.e_y = self.loop.step(
            current_time, self.x, self.y, self.theta
        )

    def core_state(self):
        return self.loop.get_state()

    def restore_core_state(self, state):
        self.loop.set_state(state)

    def _publish(self):
        loop = self.loop
        self.x_r, self.y_r, self.v_r, self.theta_r, self.e_x, self.e_y = (
            loop.x_r, loop.y_r, loop.v_r, loop.theta_r, loop.e_x, loop.e_y
        )
