"""A trapezoidal motion profile in encoder ticks, integer only.

One step per control tick. The reference starts at 0, accelerates at a
constant rate to the cruise speed, and brakes so that it arrives on the
target exactly, never past it (seed §2.3: "stop precisely at the setpoint
without overshooting"). The caller signs it per wheel.

Formats: position and speed in _q10 ticks (1/1024 tick), speed per control
tick, acceleration per control tick squared. Limits that keep every product
within +-2**30: speed <= SPEED_LIMIT_Q10 (so speed**2 < 2**30) and the braking
test is skipped while the remaining distance is beyond brake_window_q10,
where speed**2 >= 2*accel*remaining cannot hold yet. The one division is in
start(), once per motion, never in step().
"""
from shared.fixed import saturate

FRACTION_BITS = 10
ONE_Q10 = 1 << FRACTION_BITS
SPEED_LIMIT_Q10 = (1 << 15) - 1      # 32 ticks per control tick
DISTANCE_LIMIT_TICKS = (1 << 19) - 1  # target_q10 < 2**29


class TrapezoidProfile:
    def __init__(self):
        self.target_q10 = 0
        self.position_q10 = 0
        self.speed_q10 = 0
        self.cruise_q10 = 0
        self.accel_q10 = 1
        self.brake_window_q10 = 0
        self.done = True

    def start(self, distance_ticks, cruise_q10, accel_q10):
        """distance_ticks >= 0; cruise and accel in _q10 ticks per tick (per tick**2)."""
        distance_ticks = saturate(distance_ticks, 0, DISTANCE_LIMIT_TICKS)
        self.target_q10 = distance_ticks * ONE_Q10
        self.position_q10 = 0
        self.speed_q10 = 0
        self.cruise_q10 = saturate(cruise_q10, 1, SPEED_LIMIT_Q10)
        self.accel_q10 = saturate(accel_q10, 1, self.cruise_q10)
        # speed**2 < 2**30, so braking cannot be due while 2*accel*remaining >= 2**30.
        self.brake_window_q10 = (1 << 30) // (2 * self.accel_q10) - 1
        self.done = distance_ticks == 0

    def stop(self):
        self.speed_q10 = 0
        self.done = True

    def step(self):
        """Advances one control tick; returns the reference position in _q10 ticks."""
        if self.done:
            return self.position_q10
        remaining = self.target_q10 - self.position_q10
        speed = self.speed_q10
        accel = self.accel_q10
        if remaining <= self.brake_window_q10 and speed * speed >= 2 * accel * remaining:
            speed = speed - accel
            if speed < accel:
                speed = accel  # crawl the last fraction rather than stop short
        elif speed < self.cruise_q10:
            speed = speed + accel
            if speed > self.cruise_q10:
                speed = self.cruise_q10
        if speed >= remaining:
            self.position_q10 = self.target_q10
            self.speed_q10 = 0
            self.done = True
        else:
            self.position_q10 = self.position_q10 + speed
            self.speed_q10 = speed
        return self.position_q10
