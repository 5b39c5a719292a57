"""A pythonfmu slave whose doStep never returns (it sleeps) from t = ``hang_from`` s on (default
0.01 s), for the timeout tests: its first step, which a scenario's check takes, returns, unless
``hang_from`` is 0."""

import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Hang(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.hang_from = 0.01
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(
            Real("hang_from", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable)
        )

    def do_step(self, current_time, step_size):
        if current_time >= self.hang_from:
            time.sleep(3600.0)
        return True
