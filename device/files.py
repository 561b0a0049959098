"""Bounded reads of small files (calibration, config, .fis): a device node, a
fifo or a huge file is refused with a reason instead of being read forever.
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
        data = handle.read(limit + 1)
    if len(data) > limit:
        raise OSError(EFBIG, "it is larger than %d bytes, far more than any %s" % (limit, what))
    return data
