"""`alex console`'s run: the session, the script or the prompt, the record,
the signals, and STOP on the way out."""

import signal
import sys

from shared.errors import AlexError

from host.console.console import Console
from host.console.recorder import Recorder
from host.console.script_input import BoundedLines, _lenient, _load_history
from host.console.signals import SIGNAL_EXIT, Terminated, _ignore_signals, _install_signal_handlers, _signal_name
from host.link.session import LinkError, Session


def _note(text):
    print("note: %s" % text, file=sys.stderr, flush=True)


def run_console(args):
    script = None
    if args.script:
        if args.script == "-":
            script = BoundedLines(_lenient(sys.stdin), "stdin")
        else:
            try:
                # A byte that is not UTF-8 becomes U+FFFD: that line then gets
                # the usual one-line error and the script goes on.
                script = open(args.script, encoding="utf-8", errors="replace")
                script = BoundedLines(script, args.script)
            except OSError as error:
                raise AlexError("cannot read the script %s: %s" % (
                    args.script, error.strerror or error)) from None
    elif not sys.stdin.isatty():
        script = BoundedLines(_lenient(sys.stdin), "stdin")
    recorder = None
    session = None
    previous = {}
    signalled = True  # until _run returns normally: then the old handlers come back
    try:
        if args.record:
            recorder = Recorder(args.record, mode=_record_mode(args), script_path=args.script,
                                on_error=_note)
        session = Session(args.port, baudrate=args.baud, timeout_s=args.timeout,
                          retries=args.retries, boot_wait_s=args.boot_wait,
                          on_telemetry=recorder, on_event=_note)
        previous = _install_signal_handlers()
        code = _run(args, session, script, recorder)
        if code not in SIGNAL_EXIT.values():
            signalled = False
        if recorder:
            recorder.close()
            if recorder.error and code == 0:
                code = 1
        return code
    except Terminated as stop:
        # A signal before the console ran (while connecting): nothing moves yet.
        print("\n%s before the console started" % _signal_name(stop.signum), file=sys.stderr)
        return SIGNAL_EXIT.get(stop.signum, 1)
    finally:
        _ignore_signals()  # closing must not be cut short by a second signal
        if session is not None:
            session.close()
        if recorder:
            recorder.close()
        if script is not None and not script.is_stdin:
            script.close()
        # After a signal the process is on its way out: a second Ctrl-C or
        # SIGTERM must not kill it mid-exit, so the handlers stay ignored.
        for signum, handler in (previous.items() if not signalled else ()):
            try:
                signal.signal(signum, handler)
            except (ValueError, OSError):
                pass


def _record_mode(args):
    if getattr(args, "force", False) and getattr(args, "append", False):
        raise AlexError("--append and --force contradict each other: choose one")
    if getattr(args, "append", False):
        return "a"
    return "w" if getattr(args, "force", False) else None


def _run(args, session, script, recorder=None):
    session.open()
    if recorder:
        recorder.open()     # only now: a console that cannot connect leaves the file alone
    console = Console(session, speed_mm_s=args.speed, turn_speed_deg_s=args.turn_speed,
                      echo=script is not None, stdin=script,
                      color_service_factory=lambda: _open_color_service(args))
    signum = None
    history = None
    try:
        if script is None:
            history = _load_history()
            console.cmdloop()
        else:
            console.prompt = ""
            console.cmdloop(intro="")
    except KeyboardInterrupt:
        _ignore_signals()  # first: a second signal must not cut the STOP short
        signum = signal.SIGINT
    except Terminated as stop:
        _ignore_signals()
        signum = stop.signum
    finally:
        if history:
            history()
    if signum is None:
        return 1 if console.failures else 0
    _ignore_signals()
    what = "interrupted" if signum == signal.SIGINT else _signal_name(signum)
    try:
        session.request("STOP", retries=2, timeout_s=0.25)
        print("\n%s: STOP sent and acknowledged" % what, file=sys.stderr, flush=True)
    except LinkError as error:
        print("\n%s: STOP could not be confirmed (%s): the robot may still be moving "
              "until its watchdog stops it" % (what, error), file=sys.stderr, flush=True)
    return SIGNAL_EXIT.get(signum, 1)


def _open_color_service(args):
    from device.color_service import make_color_service
    service, _sim = make_color_service(hal_name=getattr(args, "color_hal", None),
                                       calibration_path=getattr(args, "calibration", None))
    return service
