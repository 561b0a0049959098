"""Small files, read and written safely, on CPython and MicroPython.

read_small_file: the bounded read of every small input (calibration, config,
.fis, the twin's parameter, course and script files): a device node, a fifo
or a huge file is refused with a reason instead of being read forever.
read_small_stream is the same bound on an open stream (stdin).
write_replacing: the one safe write of a whole file (the calibration, the
twin's EEPROM file, the CLI's --json and --plot files): a fresh temporary
file beside it, renamed over it, so a failed write leaves the old file and
nothing planted at a guessable name is followed.
MicroPython-compatible: os.stat()[0] is st_mode on both."""

S_IFMT = 0o170000
S_IFDIR = 0o040000
S_IFREG = 0o100000
EISDIR = 21
EINVAL = 22
EFBIG = 27


def file_mode(path):
    """The st_mode of path (following a symlink), or None if there is nothing there."""
    import os
    try:
        return os.stat(path)[0]
    except OSError:
        return None


def read_small_file(path, what, limit):
    """The bytes of a regular file of at most `limit` bytes. Raises OSError
    (errno EISDIR, EINVAL for a device/fifo/socket, EFBIG for too big, or the
    open's own) with a strerror that says why."""
    mode = file_mode(path)
    if mode is not None and (mode & S_IFMT) != S_IFREG:
        if (mode & S_IFMT) == S_IFDIR:
            raise OSError(EISDIR, "it is a directory")
        raise OSError(EINVAL, "it is not a regular file (a device, fifo or socket)")
    with open(path, "rb") as handle:
        return read_small_stream(handle, what, limit)


def read_small_stream(stream, what, limit):
    """At most `limit` bytes of an open binary stream, to its end; more is an
    OSError (errno EFBIG) with a strerror that says why."""
    data = stream.read(limit + 1)
    if len(data) > limit:
        raise OSError(EFBIG, "it is larger than %d bytes, far more than any %s" % (limit, what))
    return data


def _remove_quietly(path):
    import os
    try:
        os.remove(path)
    except OSError:
        pass


def real_target(path):
    """Where writing `path` should go: a symlink is followed on purpose (to its
    final target), so the link stays a link and its target is the file updated."""
    try:
        from os import path as os_path     # CPython; MicroPython has no symlinks to follow
    except ImportError:
        return path
    return os_path.realpath(path) if os_path.islink(path) else path


def _new_file_mode(path):
    import os
    mode = file_mode(path)
    if mode is not None:
        return mode & 0o7777
    try:
        umask = os.umask(0o022)
        os.umask(umask)
    except (AttributeError, OSError):
        umask = 0o022
    return 0o666 & ~umask


def write_replacing(path, data):
    """Writes bytes to path through a fresh temporary file in the same folder,
    renamed over it: a failed write leaves the old file (and no temporary), and
    nothing planted at a guessable name is followed. Raises OSError."""
    import os
    try:
        import tempfile
    except ImportError:
        tempfile = None
    if tempfile is None:        # MicroPython: no mkstemp; a fixed name beside the file
        temporary = path + ".tmp"
        try:
            with open(temporary, "wb") as handle:
                handle.write(data)
            os.rename(temporary, path)
        except OSError:
            _remove_quietly(temporary)
            raise
        return
    folder, name = os.path.split(path)
    mode = _new_file_mode(path)
    fd, temporary = tempfile.mkstemp(prefix="." + name + ".", suffix=".tmp", dir=folder or ".")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(temporary, mode)
        os.replace(temporary, path)
    except BaseException:
        _remove_quietly(temporary)
        raise
