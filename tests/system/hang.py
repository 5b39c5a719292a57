"""A pythonfmu slave whose doStep never returns (it sleeps) from t = 0.01 s on, for the timeout
tests (its first step, which a scenario's check takes, returns)."""

import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Hang(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if current_time >= 0.01:
            time.sleep(3600.0)
        return True
