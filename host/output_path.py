"""The output files of the `alex` commands: checked before a run, written after it.

check_output_path() is the one rule, called by every command that writes a
file (alex twin --trace, alex console --record, alex demo, compare and tune
--json and --plot, alex firmware cycles --json) before it reads its inputs
or runs anything long, so a typo costs nothing:
  * the path is not a directory (nor a name ending in "/");
  * it is none of the command's inputs (the same file by name, by symlink or
    by hard link: os.path.samefile) and none of its other outputs;
  * where the command has the rule (force=False), an existing non-empty
    regular file is refused until --force is given;
  * it can be written: a path that exists must be writable; for one that does
    not, the nearest folder above it that exists must be a folder and
    writable (the missing folders are made when the file is written).
A device or fifo (/dev/null, /dev/stdout) passes: it is written in place,
and a failing write (/dev/full) is a named error, as a full disk is.

After the run, write_output() writes a whole file (--json, --plot): a regular
file through device.files.write_replacing (a temporary file renamed over it,
so a failed write keeps the old file), a device in place. open_output() opens
a file that is written as the run goes (a trace, a recording). Every error
is an OutputPathError: one line, exit 2.
"""
import io
import os

from device.files import S_IFDIR, S_IFMT, S_IFREG, file_mode, real_target, write_replacing
from shared.errors import AlexError


class OutputPathError(AlexError):
    """An output file that cannot, or must not, be written."""


def _why(error):
    return error.strerror or str(error)


def same_file(a, b):
    """True if a and b are one file: by name, symlink or hard link (st_dev and
    st_ino), or, where one of them does not exist yet, the same real path."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return os.path.realpath(a) == os.path.realpath(b)


def _label(option, label):
    return label or "the %s file" % option


def check_output_path(path, option, inputs=(), outputs=(), force=None, label=None,
                      example="out", force_hint=None):
    """Refuses, with an OutputPathError, an output path the command must not
    or cannot write; returns path. option names the option ("--json");
    inputs and outputs are (option, path) pairs of the command's other files
    (a None or "-" path is skipped); force is None where the command has no
    overwrite rule (an existing file is replaced), else its --force; label
    names the file in the message (default "the OPTION file"); example is a
    file name to suggest when path is a directory."""
    label = _label(option, label)

    def fail(why):
        raise OutputPathError("cannot write %s %s: %s" % (label, path, why))

    if not path:
        raise OutputPathError("%s needs a file name" % option)
    for name, other in inputs:
        if other and other != "-" and same_file(path, other):
            fail("it is the %s file, which this command reads: writing it would destroy "
                 "it; choose another name" % name)
    for name, other in outputs:
        if other and other != "-" and same_file(path, other):
            fail("%s writes that file too: give each output its own name" % name)
    mode = file_mode(path)          # through a symlink
    if mode is not None:
        kind = mode & S_IFMT
        if kind == S_IFDIR:
            fail("it is a directory; give a file name such as %s" % os.path.join(path, example))
        if not os.access(path, os.W_OK):
            fail("it is not writable")
        if kind == S_IFREG and force is False and os.path.getsize(path) > 0:
            fail(force_hint or "it exists and would be overwritten: pass --force to replace "
                 "it, or choose another name")
        return path
    if path.endswith("/"):
        fail("it names a folder; give a file name such as %s" % os.path.join(path, example))
    folder = os.path.dirname(os.path.realpath(path))   # a dangling symlink: its target's
    while not os.path.lexists(folder):
        folder = os.path.dirname(folder)
    if not os.path.isdir(folder):
        fail("%s is a file, not a folder" % folder)
    if not os.access(folder, os.W_OK | os.X_OK):
        fail("the folder %s is not writable" % folder)
    return path


def make_parents(path, option, label=None):
    """mkdir -p of the folder that will hold path (the check let it be missing)."""
    folder = os.path.dirname(os.path.realpath(path))
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as error:
        raise OutputPathError("cannot write %s %s: cannot make the folder %s: %s" % (
            _label(option, label), path, folder, _why(error))) from None


def open_output(path, option, mode="w", label=None, **options):
    """The file opened for a run to write as it goes (its folders made)."""
    make_parents(path, option, label)
    try:
        return open(path, mode, **options)
    except OSError as error:
        raise OutputPathError("cannot write %s %s: %s" % (_label(option, label), path,
                                                         _why(error))) from None


def write_output(path, option, data, label=None):
    """Writes data (str as UTF-8, or bytes) as the whole file: a regular file
    (or a new one) through write_replacing, a device or fifo in place."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    make_parents(path, option, label)
    mode = file_mode(path)
    target = real_target(path)
    try:
        if (mode is None or (mode & S_IFMT) == S_IFREG) and \
                os.access(os.path.dirname(os.path.abspath(target)), os.W_OK):
            write_replacing(target, data)
        else:                       # a device, or a writable file in a folder that is not
            with open(path, "wb") as stream:
                stream.write(data)
    except OSError as error:
        raise OutputPathError("cannot write %s %s: %s" % (_label(option, label), path,
                                                         _why(error))) from None
    return path


def plot_format(path, option):
    """The image format a --plot path asks for, by its extension (none: png),
    checked before the run: matplotlib must be there and write that format."""
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise OutputPathError("%s needs matplotlib: pip install 'alex-robot[plot]'"
                              % option) from None
    extension = os.path.splitext(path)[1][1:].lower()
    if not extension:
        return "png"
    # pgf is LaTeX source, written only where a TeX system is installed
    supported = set(Figure().canvas.get_supported_filetypes()) - {"pgf"}
    if extension not in supported:
        raise OutputPathError("cannot write the %s file %s: matplotlib writes no .%s files; "
                              "end the name in one of %s" % (
                                  option, path, extension,
                                  ", ".join("." + e for e in sorted(supported))))
    return extension


def save_figure(figure, path, option, image_format, dpi=100):
    """The figure as image_format (plot_format's) into path, exactly that name."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format=image_format, dpi=dpi)
    return write_output(path, option, buffer.getvalue())
