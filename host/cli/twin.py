"""`alex twin`: the simulated ALEX, as a virtual Uno on a pty or running a
console script on simulated time.

    alex twin --pty [--course NAME|FILE] [--seed N] [--params FILE] [--speed X]
    alex twin --script FILE|- [--trace FILE.csv] [--course ...] [--seed N]
    ... [--eeprom FILE]   the virtual Uno's EEPROM (what SAVE stores) in FILE
    alex twin --firmware ELF --pty|--script ...   the firmware ELF in simavr as the brain

--pty prints the pty's path alone on the first stdout line and serves, paced
to the wall clock (X times faster with --speed), until SIGINT or SIGTERM:
`alex console PATH` then drives it exactly as a real Uno. --script runs the
console's commands (those of `alex console --script`) against the twin as
fast as the CPU allows, deterministically; a bad line is an error with its
line number and exit 2.
"""
import argparse
import os
import sys

from shared.errors import AlexError

from host.cli.link import BAUD, _number, _whole
from host.sim.courses import COURSE_NAMES
from host.sim.realtime import MAX_SPEED as MAX_PTY_SPEED

def register(subparsers):
    twin = subparsers.add_parser(
        "twin", help="the simulated robot: a virtual Uno on a pty, or a script on sim time",
        description="ALEX's twin: the robot's brain (shared/drive) on a plant with PMDC "
                    "motors, stiction, a battery and terrain. --pty serves it like a real "
                    "Uno; --script runs console commands on simulated time.")
    mode = twin.add_mutually_exclusive_group(required=True)
    mode.add_argument("--pty", action="store_true",
                      help="serve on a new pseudo-terminal, paced to the wall clock")
    mode.add_argument("--script", metavar="FILE",
                      help="run console commands from FILE (- for stdin) on simulated time")
    add_twin_options(twin)
    twin.add_argument("--trace", metavar="FILE.csv",
                      help="with --script: one CSV row per control tick (docs/twin.md); an "
                           "existing file is refused unless --force")
    twin.add_argument("--force", action="store_true",
                      help="with --trace: replace an existing trace file")
    # A console's heartbeat runs on the wall clock (every 80 ms): at speed X the
    # robot sees 80 X ms between beats, and its link watchdog stops a motion
    # after 250 ms of robot time. Up to 2x leaves 90 ms of robot time spare.
    twin.add_argument("--speed", type=_number(0.0, MAX_PTY_SPEED, "--speed", low_open=True),
                      default=1.0, help="with --pty: run X times faster than real time "
                      "(at most %g: the robot's 250 ms link watchdog must see a console's "
                      "heartbeat)" % MAX_PTY_SPEED)
    twin.add_argument("--link", metavar="PATH",
                      help="with --pty: also make PATH a symlink to the pty")
    twin.add_argument("--eeprom", metavar="FILE",
                      help="keep the virtual Uno's EEPROM (what SAVE stores) in FILE across "
                           "runs; a missing FILE starts erased")
    twin.add_argument("-v", "--verbose", action="store_true",
                      help="with --pty: log each command executed to stderr")
    twin.set_defaults(func=_twin)


def add_twin_options(parser):
    parser.add_argument("--course", default="flat", metavar="NAME|FILE",
                        help="terrain: one of %s, or a course TOML file (docs/twin.md)"
                             % ", ".join(COURSE_NAMES))
    parser.add_argument("--seed", type=_whole(0, 2 ** 31 - 1, "--seed"), default=0,
                        help="draws the course's details and the encoders' phase")
    parser.add_argument("--params", metavar="FILE", default=None,
                        help="a TOML file overriding host/sim/default_params.toml")
    parser.add_argument("--structure", choices=("single", "per_wheel"), default=None,
                        help="the brain's loop structure (default: ALEX's, per_wheel)")
    parser.add_argument("--hold", choices=("left", "right"), default=None,
                        help="hold that wheel still (a jammed wheel: the autopilot disconnects)")
    parser.add_argument("--baud", type=BAUD, default=115200,
                        help="the virtual Uno's UART rate (default 115200)")
    add_firmware_option(parser)
    parser.add_argument("--late-ticks", choices=("fail", "count"), default="fail",
                        help="with --firmware: a control tick that misses its lockstep step "
                             "ends the run naming its time and cause (fail, the default), or "
                             "is counted in the summary (count, for a diagnosis)")


def add_firmware_option(parser):
    parser.add_argument("--firmware", metavar="ELF", default=None,
                        help="the brain is this AVR ELF (`make -C firmware_arduino` builds "
                             "firmware_arduino/build/alex.elf) run in simavr in lockstep with "
                             "the plant, instead of the Python brain (docs/twin.md)")


def _twin(args):
    from host.sim.build import make_twin
    if args.pty:
        if args.trace:
            raise AlexError("--trace goes with --script (a pty run has no end to trace to)")
        if os.name != "posix":
            raise AlexError("alex twin --pty needs a POSIX system (Linux, macOS)")
        from host.sim.peer import run_pty_twin
        if args.firmware and args.verbose:
            raise AlexError("-v logs the Python brain's commands; with --firmware the commands "
                            "run inside the ELF (use alex console -v on the host side)")
        from host.apps.script import late_mode
        twin = make_twin(args.course, args.seed, args.params, args.structure, args.hold,
                         baud=args.baud, eeprom=args.eeprom, firmware=args.firmware,
                         late=late_mode(args))
        return run_pty_twin(twin, args)
    from host.apps.script import run_script
    return run_script(args)
