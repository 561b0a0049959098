"""The robot's brain (seed Ch. 2): what the Uno runs, and what the firmware ports.

No I/O and no clock: every control tick gets now_ms and the two encoder
counts, and leaves two signed PWMs and the autopilot state.

    config.py        the parameters and gains, as named fields, and their defaults
    profile.py       trapezoidal reference in encoder ticks (stops on the target)
    motor_output.py  start boost / minimum PWM against stiction, saturation, slew limit
    odometry.py      integer dead reckoning from the encoder counts
    controllers.py   one wheel's controller: the Uno's PID, fuzzy-tuned or not, bumpless gain changes
    brain.py         DriveBrain: profiles, forward/steering loops, the autopilot, disconnects
    robot.py         the command table (HELLO, MOVE, ...) over the brain, the link
                     watchdog and telemetry; the protocol endpoint hands it commands
"""
