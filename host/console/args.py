"""The console's argument words: whole numbers, seconds, a command's count
of words; a line that is none of them is a UsageError."""

import math


MAX_SLEEP_S = 3600.0


class UsageError(Exception):
    """A line the console cannot turn into a command."""


def _int(text, what, example):
    try:
        return int(text, 10)
    except (TypeError, ValueError):
        raise UsageError("%s must be a whole number, e.g. '%s'" % (what, example)) from None


def _seconds(text, what, example, low=0.0, high=MAX_SLEEP_S):
    """A finite number of seconds in low..high."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = None
    if value is None or not math.isfinite(value) or not low <= value <= high:
        raise UsageError("%s must be a number of seconds from %g to %g, e.g. '%s'" % (
            what, low, high, example))
    return value


def _args(line, low, high, usage):
    words = line.split()
    if not low <= len(words) <= high:
        raise UsageError("usage: " + usage)
    return words
