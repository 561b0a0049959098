"""A trivial plant for command-semantics tests: each wheel turns at a speed
proportional to its PWM beyond a deadband, with no inertia. It is not the
twin (host/sim/plant.py) and holds no robot logic: tests of what commands
mean need wheels that count, not physics."""

TICKS_PER_S_PER_PWM = 4
DEADBAND_PWM = 30


class UnitPlant:
    def __init__(self, right_slip_tps=0):
        self.right_slip_tps = right_slip_tps  # the right encoder loses this many ticks/s while driven
        self.left_mticks = 0   # thousandths of a tick
        self.right_mticks = 0
        self.left_ticks = 0
        self.right_ticks = 0

    @staticmethod
    def _speed_tps(pwm):
        magnitude = abs(pwm) - DEADBAND_PWM
        if magnitude <= 0:
            return 0
        return magnitude * TICKS_PER_S_PER_PWM * (1 if pwm > 0 else -1)

    def step(self, left_pwm, right_pwm, dt_ms):
        self.left_mticks += self._speed_tps(left_pwm) * dt_ms
        right = self._speed_tps(right_pwm)
        if right:
            right -= self.right_slip_tps if right > 0 else -self.right_slip_tps
        self.right_mticks += right * dt_ms
        self.left_ticks = int(self.left_mticks / 1000)
        self.right_ticks = int(self.right_mticks / 1000)
