"""The pressure-support ventilator as an FMI 2.0 Co-Simulation FMU (pythonfmu).

Input ``flow`` (L/s, the patient flow), output ``p_aw`` (hPa), parameters
``peep`` and ``support`` (hPa) and ``trigger_flow`` (L/s); ``breaths`` counts
the triggered breaths. Build: ``pythonfmu build -f ventilator_fmu.py pressure_support.py``.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

from pressure_support import PressureSupport


class Ventilator(Fmi2Slave):
    author = "testlung"
    description = "Flow-triggered pressure-support ventilator"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flow = 0.0
        self.p_aw = 5.0
        self.peep = 5.0
        self.support = 4.0
        self.trigger_flow = 0.1
        self.breaths = 0
        self._vent = None
        self.register_variable(Real("flow", causality=Fmi2Causality.input))
        self.register_variable(Real("p_aw", causality=Fmi2Causality.output))
        self.register_variable(Real("peep", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("support", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("trigger_flow", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Integer("breaths", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))

    def exit_initialization_mode(self):
        self._vent = PressureSupport(peep=self.peep, support=self.support, trigger_flow=self.trigger_flow)
        self.p_aw = self._vent.pressure(0.0)

    def do_step(self, current_time, step_size):
        v = self._vent
        t = current_time + step_size
        v.update(current_time, self.flow)
        self.p_aw = v.pressure(t)
        self.breaths = len(v.triggers)
        return True
