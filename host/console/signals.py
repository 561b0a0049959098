"""Ctrl-C, SIGTERM and SIGHUP: each ends the console as Ctrl-C does (STOP
first), exit 130, 143 or 129; while STOP goes out, more signals are ignored."""

import signal
import threading


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: stop the robot and leave, like Ctrl-C."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


SIGNAL_EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}
if hasattr(signal, "SIGHUP"):
    SIGNAL_EXIT[signal.SIGHUP] = 129


def _signal_name(signum):
    try:
        return signal.Signals(signum).name
    except ValueError:
        return "signal %d" % signum


def _raise_terminated(signum, frame):
    raise Terminated(signum)


def _install_signal_handlers():
    """SIGTERM and SIGHUP end the console as Ctrl-C does (STOP first)."""
    previous = {}
    if threading.current_thread() is not threading.main_thread():
        return previous
    previous[signal.SIGINT] = signal.getsignal(signal.SIGINT)  # restored after closing
    for name in ("SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None:
            previous[signum] = signal.signal(signum, _raise_terminated)
    return previous


def _ignore_signals():
    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGINT) is None:  # not installed from Python: leave it
        return
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None:
            signal.signal(signum, signal.SIG_IGN)
