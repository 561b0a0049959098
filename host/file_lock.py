"""An advisory lock beside a file that several `alex` processes read, change
and write (the colour calibration): they take turns instead of one silently
dropping what another wrote.

    with FileLock(path):
        data = read(path); change(data); write(path, data)

The lock is `fcntl.flock` on PATH.lock (beside the real file when PATH is a
symlink, so two names of one file share one lock). The lock file stays
behind: removing it would let a third process lock a fresh one while a second
still holds the old. The wait is bounded; a timeout is a named error.
"""
import errno
import os
import time

from shared.errors import AlexError

LOCK_TIMEOUT_S = 30.0
POLL_S = 0.05


class LockTimeout(AlexError):
    """Another process held the lock for longer than the timeout."""


def lock_path_for(path):
    return os.path.realpath(path) + ".lock"


class FileLock:
    def __init__(self, path, timeout_s=None, what="file"):
        self.path = path
        self.lock_path = lock_path_for(path)
        self.timeout_s = LOCK_TIMEOUT_S if timeout_s is None else timeout_s
        self.what = what
        self.fd = None

    def __enter__(self):
        try:
            import fcntl
        except ImportError:         # not POSIX: no other `alex` to race with is assumed
            return self
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
        try:
            fd = os.open(self.lock_path, flags, 0o644)
        except OSError as error:
            raise AlexError("cannot lock the %s %s: cannot open its lock file %s (%s); check that "
                            "its directory is writable" % (self.what, self.path, self.lock_path,
                                                           error.strerror or error)) from None
        deadline = time.monotonic() + self.timeout_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as error:
                if error.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    os.close(fd)
                    raise AlexError("cannot lock the %s %s (%s)" % (
                        self.what, self.path, error.strerror or error)) from None
            if time.monotonic() >= deadline:
                os.close(fd)
                raise LockTimeout(
                    "the %s %s is still locked by another process after %g s (another `alex "
                    "color` command writing it?); nothing was written: try again when it is done"
                    % (self.what, self.path, self.timeout_s))
            time.sleep(POLL_S)
        self.fd = fd
        return self

    def __exit__(self, *exc):
        if self.fd is not None:
            os.close(self.fd)       # closing the descriptor releases the flock
            self.fd = None
        return False
