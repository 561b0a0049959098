"""stdin as UTF-8 lines, whatever the locale or PYTHONIOENCODING says: a line
that is not UTF-8 (or is absurdly long) is an AlexError naming its number,
like any other bad input line, never a UnicodeDecodeError traceback."""
import sys

from shared.errors import AlexError

MAX_LINE_BYTES = 1 << 16


def _binary(stream):
    return getattr(stream, "buffer", None)


def _decode(raw, label):
    if len(raw) > MAX_LINE_BYTES:
        raise AlexError("%s is longer than %d bytes: is the input the right file?"
                        % (label, MAX_LINE_BYTES))
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise AlexError("%s is not UTF-8 text (byte 0x%02x at column %d): give text lines"
                        % (label, raw[error.start], error.start + 1)) from None


def lines(stream=None, what="stdin"):
    """(line_number, text) for each line."""
    stream = stream if stream is not None else sys.stdin
    binary = _binary(stream)
    if binary is None:              # already text (a StringIO in a test)
        for number, line in enumerate(stream, 1):
            yield number, line
        return
    number = 0
    while True:
        raw = binary.readline(MAX_LINE_BYTES + 1)
        if not raw:
            return
        number += 1
        yield number, _decode(raw, "%s line %d" % (what, number))


def readline(label, stream=None):
    """One line (for a prompt's answer), with the same checks; "" at the end."""
    stream = stream if stream is not None else sys.stdin
    binary = _binary(stream)
    if binary is None:
        return stream.readline()
    raw = binary.readline(MAX_LINE_BYTES + 1)
    return _decode(raw, label) if raw else ""
