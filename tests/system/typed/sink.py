"""A test slave that takes every FMI 2.0 type in and answers at once (direct feedthrough)."""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, String

#: pythonfmu 0.7.0 makes every variable continuous, which FMI 2.0 allows only for a Real
DISCRETE = Fmi2Variability.discrete
EXACT = Fmi2Initial.exact  # and lists no InitialUnknowns: an output starts from its start value


class Sink(Fmi2Slave):
    """twice = 2 n; negated = not flag; length = len(text); mode_value = mode (an Enumeration once patched)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n = 0
        self.flag = False
        self.text = ""
        self.mode = 1
        self.twice = 0
        self.negated = True
        self.length = 0
        self.mode_value = 1
        self.register_variable(Integer("n", causality=Fmi2Causality.input, variability=DISCRETE))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.input, variability=DISCRETE))
        self.register_variable(String("text", causality=Fmi2Causality.input, variability=DISCRETE))
        self.register_variable(Integer("mode", causality=Fmi2Causality.input, variability=DISCRETE))
        self.register_variable(
            Integer(
                "twice", causality=Fmi2Causality.output, variability=DISCRETE, initial=EXACT, getter=lambda: 2 * self.n
            )
        )
        self.register_variable(
            Boolean(
                "negated",
                causality=Fmi2Causality.output,
                variability=DISCRETE,
                initial=EXACT,
                getter=lambda: not self.flag,
            )
        )
        self.register_variable(
            Integer(
                "length",
                causality=Fmi2Causality.output,
                variability=DISCRETE,
                initial=EXACT,
                getter=lambda: len(self.text),
            )
        )
        self.register_variable(
            Integer(
                "mode_value",
                causality=Fmi2Causality.output,
                variability=DISCRETE,
                initial=EXACT,
                getter=lambda: self.mode,
            )
        )

    def do_step(self, current_time, step_size):
        return True
