"""One wheel's position controller: the Uno's integer PID, fuzzy-tuned or not.

Setpoint and measurement are that wheel's progress in ticks along the motion
(both start at 0); the output is the signed command that motor_output.py
turns into a PWM. It is FuzzyPIDUno (shared/fuzzy_pid_uno.py) with the fuzzy
layer on or off: one integer path, with every gain at a binary point fixed in
advance (shared/pid_uno.py), because the firmware ports this brain, must give
the same integers, and has its shifts as compile-time constants.

Gains change on the fly bumplessly (seed Ch. 3 retunes them every step;
SET_GAINS may change them mid-motion): the P and D change goes into the
integral. Switching the fuzzy layer on or off mid-motion is a gain change
like any other, so nothing jumps either.

Configuration (apply) allocates nothing after construction; update() neither.
"""
from shared.fuzzy_pid_uno import INPUT_Q16_MIN, FuzzyPIDUno
from shared.pid_uno import GAIN_FRACTION_BITS, Q16_FRACTION_BITS
from shared.drive.motor_output import PWM_MAX as PWM_LIMIT


def tuned_range_q16(base_q16, scale_q16, g):
    """Where the fuzzy layer may take gain g (KP, KI or KD) around its base,
    in Q16.16: base -+ 3 scales (the seed's [-3, 3] dK universes), never
    below 0: the controller's own rule, for tools that need the bounds."""
    controller = FuzzyPIDUno(-PWM_LIMIT, PWM_LIMIT)
    gains = [0, 0, 0]
    scales = [0, 0, 0]
    gains[g] = base_q16
    scales[g] = scale_q16
    controller.configure_q16(gains, INPUT_Q16_MIN, INPUT_Q16_MIN, scales)
    shift = Q16_FRACTION_BITS - GAIN_FRACTION_BITS[g]
    return controller.min_m[g] << shift, controller.max_m[g] << shift


class WheelController:
    def __init__(self, pwm_limit=PWM_LIMIT, fuzzy_system=None):
        self.pwm_limit = pwm_limit
        self.controller = FuzzyPIDUno(-pwm_limit, pwm_limit, fuzzy_system)
        self.gains_q16 = [0, 0, 0]        # in use at the last step (telemetry)

    def apply(self, gains_q16, fuzzy, ke_q16=INPUT_Q16_MIN, kec_q16=INPUT_Q16_MIN,
              scales_q16=(0, 0, 0), bumpless=False):
        """New gains (kp, ki, kd in Q16); with fuzzy, tuned around them.
        Raises ConfigError (nothing changed) if the integer path cannot hold them."""
        self.controller.configure_q16(gains_q16, ke_q16, kec_q16, scales_q16, fuzzy, bumpless)
        self._note_gains()

    def reset(self):
        self.controller.reset(0)
        self._note_gains()

    def update(self, setpoint_ticks, measured_ticks):
        output = self.controller.update(setpoint_ticks, measured_ticks)
        self._note_gains()
        return output

    def _note_gains(self):
        controller = self.controller
        gains = self.gains_q16
        for g in range(3):
            gains[g] = controller.gains_q16(g)

    def base_gains_q16(self):
        """The base gains as applied (mantissas at their binary points), in Q16."""
        controller = self.controller
        return (controller.base_gains_q16(0), controller.base_gains_q16(1),
                controller.base_gains_q16(2))
