"""The `alex` command line.

Each command group lives in its own module with a `register(subparsers)`
function, so the groups grow independently:
    host/cli/fuzzy.py  alex fuzzy ...
    host/cli/link.py   alex console / alex peer
    host/cli/color.py  alex color ...
    host/cli/twin.py   alex twin
    host/cli/demo.py   alex demo
    host/cli/tune.py   alex tune ..., alex compare
    host/cli/firmware.py  alex firmware build|size|flash|cycles
A user mistake raises shared.errors.AlexError: one line on stderr, exit 2.
Ctrl-C (SIGINT) is "alex: interrupted" and exit 130 wherever it lands: while
these imports run, while the parser is built, or in a command.
"""
import sys

INTERRUPTED = "alex: interrupted"
INTERRUPTED_EXIT = 130

try:
    import argparse
    import os

    from shared.errors import AlexError, OutputError

    from host.cli import color as color_cli, demo as demo_cli, firmware as firmware_cli
    from host.cli import fuzzy as fuzzy_cli, link as link_cli, tune as tune_cli
    from host.cli import twin as twin_cli
except KeyboardInterrupt:       # Ctrl-C at start-up: quietly, as in a command
    print(INTERRUPTED, file=sys.stderr)
    raise SystemExit(INTERRUPTED_EXIT) from None

COMMAND_GROUPS = (fuzzy_cli, link_cli, color_cli, twin_cli, tune_cli, demo_cli, firmware_cli)


def build_parser():
    parser = argparse.ArgumentParser(
        prog="alex", description="ALEX rescue robot: fuzzy PID, serial link, colour sensing")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for group in COMMAND_GROUPS:
        group.register(subparsers)
    return parser


class _CheckedStdout:
    """sys.stdout whose write errors are an OutputError, told apart from any
    other OSError (which stays a bug with its traceback)."""

    def __init__(self, stream):
        self._stream = stream

    def write(self, text):
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            raise
        except OSError as error:
            raise OutputError("cannot write to stdout: %s" % (error.strerror or error)) from None

    def flush(self):
        try:
            self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as error:
            raise OutputError("cannot write to stdout: %s" % (error.strerror or error)) from None

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _silence_stdout():
    """What is still buffered cannot be written: drop it, so the interpreter's
    own flush at exit does not fail a second time with a traceback."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, AttributeError, ValueError):
        pass


def main(argv=None):
    real_stdout = sys.stdout
    sys.stdout = _CheckedStdout(real_stdout)
    try:
        try:
            code = _main(argv)
        except SystemExit as stop:      # argparse: --help, or a usage error
            code = stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 2)
        sys.stdout.flush()
        return code
    except KeyboardInterrupt:           # before, around or in a command
        print(INTERRUPTED, file=sys.stderr)
        return INTERRUPTED_EXIT
    except OutputError as error:
        print(f"alex: error: {error}", file=sys.stderr)
        sys.stdout = real_stdout
        _silence_stdout()
        return 1
    except BrokenPipeError:
        sys.stdout = real_stdout
        _silence_stdout()
        return 0
    finally:
        sys.stdout = real_stdout


def _main(argv):
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return args.func(args) or 0
    except OutputError:
        raise
    except AlexError as error:
        print(f"alex: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
