"""A tiny TOML subset, read and written the same way on CPython and
MicroPython (which has no tomllib): enough for calibration files.

Supported: comments, [table] and [dotted.table] headers, bare keys, and values
that are "strings" (with \\" \\\\ \\n \\t escapes), integers, floats, true/false,
and one-line arrays of those. Anything else is a TomlError with its line.
"""


class TomlError(ValueError):
    def __init__(self, line_number, message):
        ValueError.__init__(self, "line %d: %s" % (line_number, message))
        self.line_number = line_number


BARE_KEY_CHARS = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-"
ESCAPES = {'"': '"', "\\": "\\", "n": "\n", "t": "\t"}


def _check_key(key, line_number):
    if not key or any(c not in BARE_KEY_CHARS for c in key):
        raise TomlError(line_number, "%r is not a bare key (letters, digits, _ and -)" % key)
    return key


def _parse_string(text, start, line_number):
    """The string starting at text[start] == '"'; returns (value, index after it)."""
    out = []
    i = start + 1
    while i < len(text):
        c = text[i]
        if c == '"':
            return "".join(out), i + 1
        if c == "\\":
            if i + 1 >= len(text) or text[i + 1] not in ESCAPES:
                raise TomlError(line_number, "unsupported escape in a string")
            out.append(ESCAPES[text[i + 1]])
            i += 2
            continue
        out.append(c)
        i += 1
    raise TomlError(line_number, "a string is not closed")


def _parse_scalar(token, line_number):
    if token == "true":
        return True
    if token == "false":
        return False
    cleaned = token.replace("_", "")
    try:
        if all(c in "+-0123456789" for c in cleaned) and cleaned not in ("", "+", "-"):
            return int(cleaned)
        if cleaned.lower() in ("nan", "+nan", "-nan", "inf", "+inf", "-inf"):
            return float(cleaned)
        if any(c in "0123456789" for c in cleaned):
            return float(cleaned)
    except ValueError:
        pass
    raise TomlError(line_number, "%r is not a value this reader knows (string, number, "
                                 "true/false or a one-line array)" % token)


def _parse_value(text, start, line_number):
    """(value, index after it) for the value starting at text[start]."""
    if text[start] == '"':
        return _parse_string(text, start, line_number)
    if text[start] == "[":
        items = []
        i = start + 1
        while True:
            while i < len(text) and text[i] in " \t":
                i += 1
            if i >= len(text):
                raise TomlError(line_number, "an array is not closed on its line")
            if text[i] == "]":
                return items, i + 1
            if text[i] == "[":
                raise TomlError(line_number, "nested arrays are not supported")
            value, i = _parse_value(text, i, line_number)
            items.append(value)
            while i < len(text) and text[i] in " \t":
                i += 1
            if i < len(text) and text[i] == ",":
                i += 1
            elif i < len(text) and text[i] != "]":
                raise TomlError(line_number, "expected ',' or ']' in an array")
    end = start
    while end < len(text) and text[end] not in ",] \t#":
        end += 1
    return _parse_scalar(text[start:end], line_number), end


def loads(text):
    root = {}
    table = root
    for line_number, raw in enumerate(text.split("\n"), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("["):
            close = line.find("]")
            if close < 0 or line[close + 1:].strip()[:1] not in ("", "#"):
                raise TomlError(line_number, "a table header must be [name] alone on its line")
            table = root
            for part in line[1:close].split("."):
                part = _check_key(part.strip(), line_number)
                if part not in table:
                    table[part] = {}
                table = table[part]
                if not isinstance(table, dict):
                    raise TomlError(line_number, "%r is already a value, not a table" % part)
            continue
        equals = line.find("=")
        if equals < 0:
            raise TomlError(line_number, "expected 'key = value' or a [table] header")
        key = _check_key(line[:equals].strip(), line_number)
        rest = line[equals + 1:].strip()
        if not rest:
            raise TomlError(line_number, "%r has no value" % key)
        value, end = _parse_value(rest, 0, line_number)
        trailing = rest[end:].strip()
        if trailing and not trailing.startswith("#"):
            raise TomlError(line_number, "unexpected text after the value of %r" % key)
        if key in table:
            raise TomlError(line_number, "%r is defined twice" % key)
        table[key] = value
    return root


def _format_value(value):
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace(
            "\n", "\\n").replace("\t", "\\t") + '"'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        return text if any(c in text for c in ".enai") else text + ".0"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_format_value(v) for v in value) + "]"
    raise TypeError("cannot write %r to TOML" % (value,))


def dumps(data, header_comment=None):
    """Values of the root first, then each table (nested tables as [a.b])."""
    lines = []
    if header_comment:
        for comment_line in header_comment.split("\n"):
            lines.append("# " + comment_line)
    _dump_table(data, "", lines)
    return "\n".join(lines).strip("\n") + "\n"


def _dump_table(table, prefix, lines):
    for key in table:
        if not isinstance(table[key], dict):
            lines.append("%s = %s" % (key, _format_value(table[key])))
    for key in table:
        if isinstance(table[key], dict):
            name = prefix + key
            has_values = any(not isinstance(v, dict) for v in table[key].values())
            if has_values or not table[key]:
                lines.append("")
                lines.append("[%s]" % name)
            _dump_table(table[key], name + ".", lines)
