"""From a controller's command to one wheel's signed PWM.

Three refinements, in this order, each against a fault the seed names or a
real gear motor has:
  * deadband compensation: a non-zero command starts at min_pwm, below which
    the motor does not turn at all ("motors could not drive ALEX at low
    torque", seed §2.1), so the loop's small corrections are not lost in it;
  * start boost: a wheel that did not move during the last tick gets at least
    boost_pwm, because breaking stiction takes more than keeping it turning;
  * saturation to +-PWM_MAX, then a slew limit on rising magnitude only
    (a drop toward 0, or a stop, is never delayed: it is the safe direction).
"""
PWM_MAX = 255


class MotorOutput:
    def __init__(self, min_pwm=0, boost_pwm=0, slew_pwm_per_tick=PWM_MAX):
        self.configure(min_pwm, boost_pwm, slew_pwm_per_tick)
        self.pwm = 0

    def configure(self, min_pwm, boost_pwm, slew_pwm_per_tick):
        self.min_pwm = min_pwm
        self.boost_pwm = boost_pwm
        self.slew_pwm_per_tick = slew_pwm_per_tick if slew_pwm_per_tick > 0 else PWM_MAX

    def stop(self):
        self.pwm = 0

    def shape(self, command, wheel_moved):
        """command: the controller's signed output; returns (and keeps) the PWM."""
        if command == 0:
            self.pwm = 0
            return 0
        magnitude = (command if command > 0 else -command) + self.min_pwm
        if not wheel_moved and magnitude < self.boost_pwm:
            magnitude = self.boost_pwm
        return self._slewed(magnitude, command > 0)

    def pass_through(self, pwm):
        """Open loop: the operator's PWM, saturated and slew-limited, no compensation."""
        if pwm == 0:
            self.pwm = 0
            return 0
        return self._slewed(pwm if pwm > 0 else -pwm, pwm > 0)

    def _slewed(self, magnitude, forward):
        if magnitude > PWM_MAX:
            magnitude = PWM_MAX
        last = self.pwm
        if last != 0 and (last > 0) == forward:
            last_magnitude = last if last > 0 else -last
        else:
            last_magnitude = 0  # reversing: the old direction's drive is released at once
        if magnitude > last_magnitude + self.slew_pwm_per_tick:
            magnitude = last_magnitude + self.slew_pwm_per_tick
        self.pwm = magnitude if forward else -magnitude
        return self.pwm
