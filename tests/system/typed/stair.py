"""A test slave with ports of every FMI 2.0 type: it counts its steps."""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String

#: pythonfmu 0.7.0 makes every variable continuous, which FMI 2.0 allows only for a Real
DISCRETE = Fmi2Variability.discrete
EXACT = Fmi2Initial.exact  # and lists no InitialUnknowns: an output starts from its start value


class Stair(Fmi2Slave):
    """count = offset + gain * (steps taken, or since the last reset); tilted = theta_b < 0;
    label = "even" or "odd" by count; mode cycles 1, 2, 3 by step (an Enumeration once patched)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.theta_b = 0.0
        self.reset = False
        self.offset = 0
        self.gain = 1
        self.steps = 0
        self.register_variable(Real("theta_b", causality=Fmi2Causality.input))
        self.register_variable(Boolean("reset", causality=Fmi2Causality.input, variability=DISCRETE))
        self.register_variable(Integer("offset", causality=Fmi2Causality.input, variability=DISCRETE))
        self.register_variable(Integer("gain", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        output = Fmi2Causality.output
        self.register_variable(
            Integer("count", causality=output, variability=DISCRETE, initial=EXACT, getter=self._count)
        )
        self.register_variable(
            Boolean("tilted", causality=output, variability=DISCRETE, initial=EXACT, getter=lambda: self.theta_b < 0.0)
        )
        self.register_variable(
            String(
                "label",
                causality=output,
                variability=DISCRETE,
                initial=EXACT,
                getter=lambda: "odd" if self._count() % 2 else "even",
            )
        )
        self.register_variable(
            Integer("mode", causality=output, variability=DISCRETE, initial=EXACT, getter=lambda: 1 + self.steps % 3)
        )

    def _count(self):
        return self.offset + self.gain * self.steps

    def do_step(self, current_time, step_size):
        self.steps = 0 if self.reset else self.steps + 1
        return True
