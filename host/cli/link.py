"""`alex console PORT` and `alex peer --pty` (the twin on flat ground): the serial link's commands."""
import argparse
import math

from shared.errors import AlexError
from shared.protocol import messages as m


def _whole(low, high, what):
    """argparse type: a whole number in low..high, or one clear message."""
    def parse(text):
        try:
            value = int(text, 0)
        except ValueError:
            raise argparse.ArgumentTypeError(
                "%s must be a whole number from %d to %d, got %r" % (what, low, high, text))
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(
                "%s must be from %d to %d, got %d" % (what, low, high, value))
        return value
    return parse


def _number(low, high, what, low_open=False):
    """argparse type: a finite number in low..high (above low if low_open)."""
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            value = None
        if value is None or not math.isfinite(value) or value > high or value < low or (
                low_open and value == low):
            raise argparse.ArgumentTypeError("%s must be a number %s %g %s %g, got %r" % (
                what, "above" if low_open else "from", low, "and at most" if low_open else "to",
                high, text))
        return value
    return parse


def _field_range(message, field):
    for f in m.BY_NAME[message].fields:
        if f[0] == field:
            return f[2], f[3]
    raise KeyError(field)


BAUD = _whole(50, 4000000, "the baud rate")
MOVE_SPEED = _field_range("MOVE", "speed_mm_s")
TURN_SPEED = _field_range("TURN", "speed_deg_s")


def register(subparsers):
    console = subparsers.add_parser(
        "console", help="operator console for the robot over a serial port",
        description="Drive the robot from a prompt (or a script). PORT is a device "
                    "(/dev/ttyACM0, COM3), a pty path, or a pyserial URL "
                    "(socket://host:port, alextwin:// or alexpeer:// for the twin in-process).")
    console.add_argument("port", metavar="PORT")
    console.add_argument("--baud", type=BAUD, default=115200,
                         help="the line's baud rate (default 115200)")
    console.add_argument("--script", metavar="FILE",
                         help="run the commands in FILE ('-' for stdin) and exit; "
                              "the exit code is 1 if any command failed")
    console.add_argument("--record", metavar="FILE.csv",
                         help="record telemetry to a CSV file (an existing file is refused "
                              "unless --append or --force)")
    console.add_argument("--append", action="store_true",
                         help="with --record: add rows to an existing file")
    console.add_argument("--force", action="store_true",
                         help="with --record: replace an existing file")
    console.add_argument("--speed", type=_whole(MOVE_SPEED[0], MOVE_SPEED[1], "--speed"),
                         default=150, metavar="MM_S",
                         help="speed for f/b/goto (mm/s, %d..%d, default 150)" % MOVE_SPEED)
    console.add_argument("--turn-speed", type=_whole(TURN_SPEED[0], TURN_SPEED[1], "--turn-speed"),
                         default=90, metavar="DEG_S",
                         help="speed for l/r (deg/s, %d..%d, default 90)" % TURN_SPEED)
    console.add_argument("--timeout", type=_number(0.0, 60.0, "--timeout", low_open=True),
                         default=0.25, metavar="S",
                         help="reply timeout per attempt (above 0, at most 60 s; default 0.25 s)")
    console.add_argument("--retries", type=_whole(0, 100, "--retries"), default=3,
                         help="retransmits per command after a timeout (0..100, default 3)")
    console.add_argument("--boot-wait", type=_number(0.0, 60.0, "--boot-wait"), default=None,
                         metavar="S",
                         help="wait after opening (default: 2 s for a real port, 0 for a pty/URL)")
    console.add_argument("--color-hal", metavar="HAL", default=None,
                         help="HAL of the colour sensor for the `color` command: lgpio, "
                              "rpigpio, machine or sim (default: $ALEX_HAL, else lgpio)")
    console.add_argument("--calibration", metavar="FILE", default=None,
                         help="colour calibration file (default: the one `alex color "
                              "calibrate` wrote)")
    console.set_defaults(func=_console)

    peer = subparsers.add_parser(
        "peer", help="the twin on flat ground on a pty (alex twin --pty --course flat)",
        description="The simulated robot (see alex twin) on flat ground, on a pty, paced to "
                    "the wall clock. It prints the pty path alone on its first line and "
                    "serves until SIGINT/SIGTERM.")
    peer.add_argument("--pty", action="store_true", required=True,
                      help="serve on a new pseudo-terminal (the only transport so far)")
    peer.add_argument("--link", metavar="PATH", help="also make PATH a symlink to the pty (a symlink already there is "
                           "replaced; a file or directory there is refused)")
    peer.add_argument("--baud", type=BAUD, default=115200,
                      help="the virtual Uno's UART rate (default 115200)")
    peer.add_argument("--hold", choices=("left", "right"), default=None,
                      help="hold that wheel still (drives the autopilot into DISCONNECTED)")
    peer.add_argument("--build-id", type=_whole(0, 0xFFFFFFFF, "--build-id"), default=0xA1E00001,
                      help="the build id VERSION reports (0..0xFFFFFFFF)")
    peer.add_argument("-v", "--verbose", action="store_true",
                      help="log each command executed to stderr")
    peer.set_defaults(func=_peer)


def _console(args):
    from host.console import run_console
    return run_console(args)


def _peer(args):
    import os
    if os.name != "posix":
        raise AlexError("alex peer --pty needs a POSIX system (Linux, macOS)")
    from host.sim.peer import run_pty_twin
    from host.sim.build import make_twin
    twin = make_twin("flat", 0, hold=args.hold, build_id=args.build_id, baud=args.baud)
    return run_pty_twin(twin, args, who="peer")
