"""The `alex` command line.

Each command group lives in its own module with a `register(subparsers)`
function, so the groups grow independently:
    host/fuzzy_cli.py  alex fuzzy ...
    host/link_cli.py   alex console / alex peer
    host/color_cli.py  alex color ...
    host/tune_cli.py   alex tune ...
A user mistake raises shared.errors.AlexError: one line on stderr, exit 2.
"""
import argparse
import sys

from shared.errors import AlexError

from host import color_cli, fuzzy_cli, link_cli, tune_cli

COMMAND_GROUPS = (fuzzy_cli, link_cli, color_cli, tune_cli)


def build_parser():
    parser = argparse.ArgumentParser(
        prog="alex", description="ALEX rescue robot: fuzzy PID, serial link, colour sensing")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for group in COMMAND_GROUPS:
        group.register(subparsers)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return args.func(args) or 0
    except AlexError as error:
        print(f"alex: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("alex: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
