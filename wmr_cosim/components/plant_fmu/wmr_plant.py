"""Slave of the plant FMU: forwards to :class:`wmr_cosim.core.plant.WheeledMobileRobot`."""

from wmr_cosim.components.fmi2 import Fmi2Slave, StepRefused
from wmr_cosim.components.plant_fmu import interface
from wmr_cosim.core.plant import WheeledMobileRobot


class WmrPlant(Fmi2Slave):
    MODEL_NAME = interface.MODEL_NAME
    VARIABLES = interface.VARIABLES
    STOP_TIME = interface.STOP_TIME
    description = interface.DESCRIPTION

    def parameters_changed(self):
        # The outputs show the initial state as soon as it is set.
        for param, output in interface.INITIAL_STATE.items():
            setattr(self, output, float(getattr(self, param)))

    def initialize(self):
        params, state = interface.core_objects(self.parameter_values())
        self.robot = WheeledMobileRobot(params, state)
        self.x, self.y, self.theta, self.v, self.a_v, self.omega = self.robot.state

    def step(self, current_time, step_size):
        if not step_size > 0.0:
            raise StepRefused(f"communication step {step_size!r} s is not allowed: it must be > 0")
        self.x, self.y, self.theta, self.v, self.a_v, self.omega = self.robot.advance(
            self.u1, self.u2, self.d1, self.d2, step_size
        )

    def core_state(self):
        return self.robot.get_state()

    def restore_core_state(self, state):
        self.robot.set_state(state)
