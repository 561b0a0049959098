"""`alex firmware`: the Uno firmware from this machine.

    alex firmware build [-v]                    make -C firmware_arduino
    alex firmware size [--elf PATH] [--json] [--symbols N]   flash, static RAM and the
                                                stack's static worst case against the
                                                Uno's 32,256 B and 2,048 B; the N largest
                                                symbols
    alex firmware flash [--port P] [--attempts N] [--timeout S]
    alex firmware cycles [--elf PATH] [--json FILE] [--scripts N] [--seed N]
                                                     cycles in simavr (tools/uno_sim)

size exits 0 when the firmware fits the Uno, else a one-line error (exit 2).
docs/firmware.md: wiring, building with the Arduino IDE or arduino-cli, flashing.
"""
import importlib
import json
import sys

from shared.errors import AlexError

from host.firmware import build, stack_depth
from host.cli.link import _whole
from host.output_path import check_output_path, make_parents


def register(subparsers):
    firmware = subparsers.add_parser(
        "firmware", help="the Uno firmware: build, size, flash, cycles",
        description="Build the Arduino Uno firmware (firmware_arduino/) on Debian's "
                    "arduino-mk, check its size, flash it with avrdude, or count its "
                    "cycles in simavr.")
    commands = firmware.add_subparsers(dest="firmware_command", metavar="COMMAND")
    firmware.set_defaults(func=lambda args: _usage(firmware))

    build_cmd = commands.add_parser("build", help="make -C firmware_arduino: build/alex.elf, .hex")
    build_cmd.add_argument("-v", "--verbose", action="store_true", help="show make's output")
    build_cmd.set_defaults(func=_build)

    size = commands.add_parser("size", help="flash, RAM and stack against the Uno's limits")
    size.add_argument("--elf", default=None, metavar="PATH",
                      help="the ELF (default firmware_arduino/build/alex.elf)")
    size.add_argument("--json", action="store_true", help="print the figures as JSON")
    size.add_argument("--symbols", type=_whole(1, 10000, "--symbols"), default=0, metavar="N",
                      help="also list the N largest symbols (avr-nm --size-sort)")
    size.set_defaults(func=_size)

    flash = commands.add_parser("flash", help="write build/alex.hex to an Uno with avrdude")
    flash.add_argument("--port", default=None, metavar="P",
                       help="the Uno's serial port (default: /dev/alex-uno, else the one "
                            "/dev/ttyACM* or /dev/ttyUSB*)")
    flash.add_argument("--hex", default=None, metavar="PATH",
                       help="the HEX file (default firmware_arduino/build/alex.hex)")
    flash.add_argument("--attempts", type=_whole(1, 100, "--attempts"), default=None,
                       help="times avrdude tries to reach the bootloader (avrdude 7+; "
                            "its default is 10)")
    flash.add_argument("--timeout", type=_whole(1, 3600, "--timeout"),
                       default=build.FLASH_TIMEOUT_S, metavar="S",
                       help="give up after S seconds (default %d)" % build.FLASH_TIMEOUT_S)
    flash.set_defaults(func=_flash)

    cycles = commands.add_parser("cycles", help="cycles per update in simavr (tools/uno_sim)")
    cycles.add_argument("--elf", default=None, metavar="PATH", help="the ELF to measure")
    cycles.add_argument("--json", default=None, metavar="FILE",
                        help="also write min/median/max per measurement to FILE")
    cycles.add_argument("--scripts", type=_whole(1, 100000, "--scripts"), default=200, metavar="N",
                        help="seeded random command scripts run on the sketch (default 200)")
    cycles.add_argument("--first-seed", type=_whole(0, 2**31, "--first-seed"), default=0,
                        metavar="N", help="the scripts' first seed (default 0)")
    cycles.add_argument("--seed", type=_whole(0, 2**31, "--seed"), default=None, metavar="N",
                        help="replay one script: the seed printed as the worst")
    cycles.set_defaults(func=_cycles)


def _usage(parser):
    parser.print_help(sys.stderr)
    return 2


def _build(args):
    try:
        elf = build.build_firmware(verbose=args.verbose)
    except build.FirmwareError as error:
        output = getattr(error, "output", "")
        if output:
            print(output, file=sys.stderr)
        raise
    print("built %s and %s" % (elf.relative_to(build.REPO_ROOT),
                               build.HEX.relative_to(build.REPO_ROOT)))
    for line in _size_lines(_figures(elf)):
        print(line)
    return 0


def _figures(elf):
    sizes = build.elf_sizes(elf)
    return build.size_report(sizes, stack_depth.bounded_or_error(elf, sizes["ram"]))


def _size_lines(report):
    return build.size_lines(report) + [stack_depth.stack_line(report["stack"])]


def _size(args):
    elf = args.elf or build.ELF
    report = _figures(elf)
    symbols = build.largest_symbols(elf, args.symbols) if args.symbols else []
    if args.json:
        if args.symbols:
            report["symbols"] = [{"bytes": n, "kind": kind, "name": name}
                                 for n, kind, name in symbols]
        print(json.dumps(dict(report, elf=str(elf)), indent=2, sort_keys=True))
    else:
        print(str(elf))
        for line in _size_lines(report):
            print(line)
        for n, kind, name in symbols:
            print("%7d %s %s" % (n, kind, name))
    error = build.fit_error(report)
    if error:
        raise error
    return 0


def _flash(args):
    port = build.flash(hex_path=args.hex or build.HEX, port=args.port, attempts=args.attempts,
                       timeout_s=args.timeout)
    print("flashed %s to the Uno on %s" % (args.hex or build.HEX.relative_to(build.REPO_ROOT), port))
    return 0


def _cycles(args):
    if args.json:       # before the build and the run (host/output_path.py)
        check_output_path(args.json, "--json", inputs=[("--elf", args.elf)],
                          example="cycles.json")
        make_parents(args.json, "--json")
    # The simavr harness is tools/uno_sim's; imported only when asked for, so
    # the rest of `alex firmware` works without it.
    try:
        cycles = importlib.import_module("host.firmware.cycles")
    except ModuleNotFoundError as error:
        if error.name not in ("host.firmware.cycles",):
            raise
        raise AlexError("alex firmware cycles: the simavr harness is not built yet "
                        "(host/firmware/cycles.py and tools/uno_sim/ are missing)") from None
    return cycles.cycles_command(args)
