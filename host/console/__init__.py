"""`alex console PORT`: the operator's prompt.

Short commands (type `help` for the list): f 200, b 100, l 90, r 90, goto LF,
stop, status, gains, gains set kp_f=8 ..., params, params set track_um=140000,
save, telemetry on 20 / off, clear, wait, ping, drive L R [MS], check (the
wheels' wiring, on blocks), stats, color [N], quit.
A bad line gets one line saying what is wrong and the console goes on; a
NACK prints its error name. --script FILE (or commands piped on stdin) runs
them without a prompt; the exit code is 1 if any line failed. Ctrl-C,
SIGTERM and SIGHUP send STOP (and say whether it was confirmed) before it
exits, and the --record CSV is flushed and closed.
"""
# The package, by concern: console.py (the Console and what a line becomes),
# motion.py and settings.py (its commands), args.py, recorder.py,
# signals.py, script_input.py, run.py (`alex console`), wheel_check.py.
from host.console.args import UsageError  # noqa: F401
from host.console.console import Console  # noqa: F401
from host.console.recorder import Recorder  # noqa: F401
from host.console.run import run_console  # noqa: F401
