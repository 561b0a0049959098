"""The twin: a brain in the slot driving the plant, in lockstep, 1 ms a step.

The plant owns time. At each step, at time t: the brain reads the encoder
counts and sets its PWMs (a control tick runs every CONTROL_PERIOD_MS),
then the plant integrates from t to t + 1 ms under those PWMs. Bytes written
with write() reach the brain through its UART; read() returns what it sent.

The trace (trace=a text file) has one row per control tick:
    time_ms, state, left_ticks, right_ticks, left_pwm, right_pwm,
    x_mm, y_mm, heading_mdeg                  (the brain's own odometry)
    plant_x_mm, plant_y_mm, plant_heading_mdeg (the plant's truth)
The first nine columns are the brain's integers: the firmware in simavr
writes the same, so the two traces compare row for row.
"""
import math

from shared.errors import ConfigError

from host.sim.brain_slot import PythonBrain
from host.sim.courses import make_course
from host.sim.params import load_params
from host.sim.plant import Plant

TRACE_COLUMNS = ("time_ms", "state", "left_ticks", "right_ticks", "left_pwm", "right_pwm",
                 "x_mm", "y_mm", "heading_mdeg", "plant_x_mm", "plant_y_mm",
                 "plant_heading_mdeg")
MDEG_PER_RAD = 180000.0 / math.pi
STEP_S = 0.001


def check_step(params, source="the twin's parameters"):
    """The twin runs the brain and the plant in lockstep, 1 ms a step: a
    [sim] dt_s other than 0.001 (which host.sim.plant.Plant alone takes, down
    to 1e-5) is a ConfigError naming source."""
    dt_s = params.sim.dt_s
    if abs(dt_s * 1000.0 - 1.0) > 1e-9:
        raise ConfigError("%s: [sim] dt_s = %g: the twin steps the plant in lockstep with the "
                          "brain, 1 ms a step, so it needs dt_s = 0.001 (smaller steps are for "
                          "host.sim.plant.Plant on its own)" % (source, dt_s))


class Twin:
    def __init__(self, params=None, course=None, seed=0, brain=None, trace=None,
                 on_tick=None):
        self.params = load_params() if params is None else params
        self.course = make_course("flat", seed) if course is None else course
        self.seed = seed
        self.plant = Plant(self.params, self.course, seed)
        check_step(self.params)
        self.brain = brain or PythonBrain()
        self.now_ms = 0
        self.trace = None
        self.trace_rows = 0
        self.on_tick = on_tick  # on_tick(twin) after every control tick (progress, metrics)
        if trace is not None:
            self.attach_trace(trace)

    def attach_trace(self, trace):
        """Traces from now on into trace (a text file), its header first: a
        caller opens the file only once the twin is built, so a bad input
        never costs an existing trace."""
        self.trace = trace
        trace.write(",".join(TRACE_COLUMNS) + "\n")

    def write(self, data):
        self.brain.write(data)

    def read(self):
        return self.brain.read()

    def run_ms(self, duration_ms):
        plant = self.plant
        brain = self.brain
        trace = self.trace
        on_tick = self.on_tick
        for _ in range(duration_ms):
            brain.step(self.now_ms, plant.left_ticks, plant.right_ticks)
            if brain.control_ticked:
                if trace is not None:
                    self._trace_row()
                if on_tick is not None:
                    on_tick(self)
            plant.step(brain.left_pwm, brain.right_pwm)
            self.now_ms += 1

    def run_until(self, done, timeout_ms, chunk_ms=10):
        """Runs until done(twin) is true (checked every chunk_ms) or timeout_ms."""
        end = self.now_ms + timeout_ms
        while self.now_ms < end:
            if done(self):
                return True
            self.run_ms(min(chunk_ms, end - self.now_ms))
        return done(self)

    def _trace_row(self):
        plant = self.plant
        row = (self.now_ms,) + tuple(self.brain.trace_row())
        self.trace.write("%d,%d,%d,%d,%d,%d,%d,%d,%d,%.1f,%.1f,%d\n" % (
            row + (plant.x_mm, plant.y_mm, int(round(plant.heading_rad * MDEG_PER_RAD)))))
        self.trace_rows += 1
