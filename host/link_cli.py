"""`alex console PORT` and `alex peer --pty`: the serial link's commands."""
from shared.errors import AlexError


def register(subparsers):
    console = subparsers.add_parser(
        "console", help="operator console for the robot over a serial port",
        description="Drive the robot from a prompt (or a script). PORT is a device "
                    "(/dev/ttyACM0, COM3), a pty path, or a pyserial URL "
                    "(socket://host:port, alexpeer:// for the in-process stand-in).")
    console.add_argument("port", metavar="PORT")
    console.add_argument("--baud", type=int, default=115200)
    console.add_argument("--script", metavar="FILE",
                         help="run the commands in FILE ('-' for stdin) and exit; "
                              "the exit code is 1 if any command failed")
    console.add_argument("--record", metavar="FILE.csv", help="record telemetry to a CSV file")
    console.add_argument("--speed", type=int, default=150, metavar="MM_S",
                         help="speed for f/b/goto (mm/s, default 150)")
    console.add_argument("--turn-speed", type=int, default=90, metavar="DEG_S",
                         help="speed for l/r (deg/s, default 90)")
    console.add_argument("--timeout", type=float, default=0.25, metavar="S",
                         help="reply timeout per attempt (default 0.25 s)")
    console.add_argument("--retries", type=int, default=3)
    console.add_argument("--boot-wait", type=float, default=None, metavar="S",
                         help="wait after opening (default: 2 s for a real port, 0 for a pty/URL)")
    console.add_argument("--color-hal", metavar="HAL", default=None,
                         help="HAL of the colour sensor for the `color` command: lgpio, "
                              "rpigpio, machine or sim (default: $ALEX_HAL, else lgpio)")
    console.add_argument("--calibration", metavar="FILE", default=None,
                         help="colour calibration file (default: the one `alex color "
                              "calibrate` wrote)")
    console.set_defaults(func=_console)

    peer = subparsers.add_parser(
        "peer", help="stand-in robot on a pty, for tests and demos",
        description="Answers the ALEX protocol with no physics. With --pty it prints "
                    "the pty path alone on its first line and serves until SIGINT/SIGTERM.")
    peer.add_argument("--pty", action="store_true", required=True,
                      help="serve on a new pseudo-terminal (the only transport so far)")
    peer.add_argument("--link", metavar="PATH", help="also make PATH a symlink to the pty")
    peer.add_argument("--baud", type=int, default=None,
                      help="pace output as a UART at this baud rate would (default: unpaced)")
    peer.add_argument("--slip-ticks-per-s", type=float, default=0.0, metavar="N",
                      help="right encoder loses N ticks/s during autopilot motion "
                           "(drives the autopilot into DISCONNECTED)")
    peer.add_argument("--build-id", type=lambda s: int(s, 0), default=0xA1E00001)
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
    from host.peer import run_pty_peer
    return run_pty_peer(args)
