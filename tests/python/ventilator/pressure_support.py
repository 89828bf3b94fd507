"""A pressure-support ventilator, flow-triggered: the model the tests couple to TestLung.

Pure Python, no FMI: the same logic runs inside a Python master loop and inside
the pythonfmu ventilator FMU (``ventilator_fmu.py``). Units are those of the
TestLung FMU: hPa, L/s, s.

Expiration: the airway pressure is PEEP. When the patient's own effort draws a
flow above ``trigger_flow`` (and at least ``refractory`` s after the last
breath started), inspiration starts: the pressure ramps to PEEP + ``support``
over ``rise_time``. It cycles back to expiration when the flow falls below
``cycle_fraction`` of the breath's peak flow (after ``min_insp``), or after
``max_insp``.
"""


class PressureSupport:
    def __init__(self, peep=5.0, support=4.0, trigger_flow=0.1, rise_time=0.05,
                 cycle_fraction=0.25, min_insp=0.3, max_insp=2.0, refractory=1.0):
        self.peep = peep
        self.support = support
        self.trigger_flow = trigger_flow
        self.rise_time = rise_time
        self.cycle_fraction = cycle_fraction
        self.min_insp = min_insp
        self.max_insp = max_insp
        self.refractory = refractory
        self.inspiring = False
        self.breath_start = -1e9
        self.peak_flow = 0.0
        self.triggers = []

    def pressure(self, t):
        """Airway pressure (hPa) commanded at time t."""
        if not self.inspiring:
            return self.peep
        ramp = min(1.0, (t - self.breath_start) / self.rise_time) if self.rise_time > 0 else 1.0
        return self.peep + self.support * ramp

    def update(self, t, flow):
        """Advance the state machine with the flow (L/s) measured at time t."""
        if self.inspiring:
            self.peak_flow = max(self.peak_flow, flow)
            dt = t - self.breath_start
            if dt >= self.max_insp or (dt >= self.min_insp and flow < self.cycle_fraction * self.peak_flow):
                self.inspiring = False
        elif flow > self.trigger_flow and t - self.breath_start >= self.refractory:
            self.inspiring = True
            self.breath_start = t
            self.peak_flow = flow
            self.triggers.append(t)
