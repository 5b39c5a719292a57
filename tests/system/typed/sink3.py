"""The sink of sink.py as an FMI 3.0 slave (pythonfmu3): Int32, Boolean and String ports."""

from pythonfmu3 import Boolean, Float64, Fmi3Causality, Fmi3Slave, Fmi3Variability, Int32, String

DISCRETE = Fmi3Variability.discrete


class Sink3(Fmi3Slave):
    """twice = 2 n; negated = not flag; length = len(text); rate = 3 theta_b."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n = 0
        self.flag = False
        self.text = ""
        self.theta_b = 0.0
        self.time = 0.0
        output, input_ = Fmi3Causality.output, Fmi3Causality.input
        self.register_variable(Float64("time", causality=Fmi3Causality.independent))
        self.register_variable(Int32("n", causality=input_, variability=DISCRETE, start=0))
        self.register_variable(Boolean("flag", causality=input_, variability=DISCRETE, start=False))
        self.register_variable(String("text", causality=input_, variability=DISCRETE, start=""))
        self.register_variable(Float64("theta_b", causality=input_, start=0.0))
        self.register_variable(Int32("twice", causality=output, variability=DISCRETE, getter=lambda: 2 * self.n))
        self.register_variable(Boolean("negated", causality=output, variability=DISCRETE, getter=lambda: not self.flag))
        self.register_variable(Int32("length", causality=output, variability=DISCRETE, getter=lambda: len(self.text)))
        self.register_variable(Float64("rate", causality=output, getter=lambda: 3.0 * self.theta_b))

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        return True
