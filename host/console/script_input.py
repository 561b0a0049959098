"""Where the console's lines come from: a script or stdin, each line at
most MAX_SCRIPT_LINE characters and decoded leniently, or the prompt with
its history file."""

import os
import sys

from shared.errors import AlexError


HISTORY_FILE = os.path.expanduser("~/.alex_console_history")
MAX_SCRIPT_LINE = 4096


class BoundedLines:
    """A script's lines, each at most MAX_SCRIPT_LINE characters: a file with
    no newline (/dev/zero, a binary) ends the console with one clear error
    instead of growing one line without limit."""

    def __init__(self, stream, name):
        self.stream = stream
        self.name = name
        self.is_stdin = stream is sys.stdin
        self.line_number = 0
        self.at_end = False     # cmd.Cmd turns the end into the line 'EOF': tell them apart

    def readline(self):
        line = self.stream.readline(MAX_SCRIPT_LINE + 1)
        self.at_end = not line
        self.line_number += 1
        if len(line) > MAX_SCRIPT_LINE:
            raise AlexError("script %s: line %d is longer than %d characters: is it a text file "
                            "of console commands?" % (self.name, self.line_number, MAX_SCRIPT_LINE))
        return line

    def close(self):
        self.stream.close()


def _lenient(stream):
    """stdin that turns bytes that are not UTF-8 into U+FFFD instead of raising."""
    try:
        stream.reconfigure(errors="replace")
    except (AttributeError, ValueError, OSError):
        pass
    return stream


def _load_history():
    try:
        import readline
    except ImportError:
        return None
    try:
        readline.read_history_file(HISTORY_FILE)
    except OSError:
        pass
    readline.set_history_length(1000)

    def save():
        try:
            readline.write_history_file(HISTORY_FILE)
        except OSError:
            pass
    return save
