"""A simulated TCS3200 on the sim HAL: the square wave on OUT follows the S0-S3
pins the driver sets and a scene (what card, how far, how lit), through the
sensor model of shared/color/sensor_model.py. The driver runs unchanged on it.

    hal = SimHal(edge_jitter_us=2.0)
    sensor = SimTCS3200(hal, pins, SimScene("red", distance_cm=5))
    driver = TCS3200(hal, **pins)   # reads red at 5 cm, with noise and jitter

scene.law picks the distance law, scene.stray the stray light (both from the
sensor model). scene.fault: None, "no_signal" (unplugged / LED off: OUT stays low),
"stuck_high" (OUT shorted high) or a scene.forced_frequency_hz that overrides
the model (e.g. interference far above the sensor's full scale).
"""
from shared.color.sensor_model import SensorModel

# S2/S3 levels -> index into the model's (r, g, b, clear)
FILTER_INDEX = {(0, 0): 0, (1, 1): 1, (0, 1): 2, (1, 0): 3}
# S0/S1 levels -> output scaling in percent (0: powered down)
SCALING_PERCENT = {(0, 0): 0, (0, 1): 2, (1, 0): 20, (1, 1): 100}
SETTLE_US = 1.0     # datasheet: output valid one period + 1 µs after a change


class SimScene:
    def __init__(self, color="white", distance_cm=4.0, gain=1.0, ambient_hz=0.0,
                 noise=0.0, fault=None, forced_frequency_hz=None, stray=0.0, law=None):
        self.color = color          # None: sensor covered (the dark reference)
        self.stray = stray          # fraction of the white card's 2 cm level, on every channel
        self.law = law              # a distance law of shared/color/laws.py; None: the model's
        self.distance_cm = distance_cm
        self.gain = gain
        self.ambient_hz = ambient_hz
        self.noise = noise
        self.fault = fault
        self.forced_frequency_hz = forced_frequency_hz


class SimTCS3200:
    def __init__(self, hal, s0, s1, s2, s3, out, scene=None, model=None):
        self.hal = hal
        self.pins = (s0, s1, s2, s3)
        self.scene = scene or SimScene()
        self.model = model or SensorModel()
        self.frequency_hz = 0.0
        self._next_edge_us = None
        hal.attach(out, self)
        hal.add_listener(self._pin_changed)
        self.refresh()

    def _pin_changed(self, pin_id, level, now_us):
        if pin_id in self.pins:
            self.refresh()

    def refresh(self):
        """Draw the output frequency for the current pins and scene (a new
        noise sample), with the phase the datasheet allows after a change."""
        hal = self.hal
        levels = [hal._levels.get(p, 0) for p in self.pins]
        scaling = SCALING_PERCENT[(levels[0], levels[1])]
        channel = FILTER_INDEX[(levels[2], levels[3])]
        scene = self.scene
        if scene.fault in ("no_signal", "stuck_high") or scaling == 0:
            self.frequency_hz = 0.0
        elif scene.forced_frequency_hz is not None:
            self.frequency_hz = scene.forced_frequency_hz
        else:
            if scene.law and scene.law != self.model.law:
                self.model = SensorModel(law=scene.law)
            self.frequency_hz = self.model.channels_hz(
                scene.color, scene.distance_cm, scene.gain, scene.ambient_hz, scaling,
                scene.noise, hal.rng, stray=scene.stray)[channel]
        if self.frequency_hz > 0:
            period_us = 1e6 / self.frequency_hz
            self._next_edge_us = hal.now_us + SETTLE_US + hal.rng.uniform(0.0, period_us)
        else:
            self._next_edge_us = None

    def next_edge_us(self, now_us):
        if self._next_edge_us is None:
            return None
        period_us = 1e6 / self.frequency_hz
        if self._next_edge_us < now_us:    # edges nobody was listening for
            missed = int((now_us - self._next_edge_us) / period_us) + 1
            self._next_edge_us += missed * period_us
        edge_us = self._next_edge_us
        self._next_edge_us += period_us
        return edge_us

    def level(self, now_us):
        if self.scene.fault == "stuck_high":
            return 1
        if self._next_edge_us is None:
            return 0
        period_us = 1e6 / self.frequency_hz
        since_rise = (now_us - (self._next_edge_us - period_us)) % period_us
        return 1 if since_rise < period_us / 2 else 0
