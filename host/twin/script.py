"""`alex twin --script`: the real console and Session, on simulated time.

The script is read whole first (a missing file is an error before anything
runs). Each line goes to the console exactly as `alex console --script`
would send it; the twin advances only while a command waits for its reply
and through `wait` and `sleep`, so the run is as fast as the CPU allows and
the same script, course and seed give the same trace, byte for byte.
A line that is not a command stops the run: its line number, exit 2.
A refused command (a NACK) is reported with its line number and the run
goes on; the exit code is then 1. With --firmware, a late control tick
(host/twin/firmware_brain.py LateTickError) ends the run with its twin time
and cause (exit 2); with --late-ticks count it is counted instead, the count
is in the summary line and the exit code is 1.
"""
import io
import sys

from shared.drive.config import CONTROL_PERIOD_MS
from shared.errors import AlexError

from host.console import Console
from host.link.session import Session
from host.twin.brain_slot import late_summary
from host.twin.build import make_twin
from host.twin.sim_port import SimClock, SimTimePort

SCRIPT_SESSION_ID = 1  # fixed, so the run does not depend on a random draw
# A command's slot on the host's timeline: it goes out 1 ms after a control
# tick and the next one no earlier than this after it (and once its reply is
# in). Two control periods: a reply that waits behind telemetry in the
# firmware's transmit ring takes up to ~11 ms, where the Python brain's took
# 6 (issue 17); with one period the two hosts' timelines then parted by 10 ms.
COMMAND_SLOT_MS = 2 * CONTROL_PERIOD_MS


class BadScriptLine(AlexError):
    """A script line that is not a console command."""


class ScriptConsole(Console):
    def __init__(self, session, lines, clock, stdout, brain=None, port=None):
        super().__init__(session, echo=True, stdin=io.StringIO("".join(lines)),
                         stdout=stdout, clock=clock)
        self.prompt = ""
        self.line_number = 0
        self.bad_line = None
        self.brain = brain
        self.port = port

    def _brain_failure(self):
        return getattr(self.brain, "failure", None)

    def onecmd(self, line):
        stop = super().onecmd(line)
        failure = self._brain_failure()
        if failure is not None:     # the co-simulation broke: the run is over, by name
            raise failure
        return stop

    def precmd(self, line):
        self.line_number += 1
        # the host's side is up to date with the twin's time before each line
        if self.port is not None:
            self.port.settle()
        return super().precmd(line)

    def fail(self, text):
        if self._brain_failure() is not None:
            return                  # onecmd raises it, alone
        super().fail("line %d: %s" % (self.line_number, text))

    def usage_error(self, message):
        self.bad_line = "line %d: %s" % (self.line_number, message)
        return True  # ends the run


def _read_script(path):
    try:
        if path == "-":
            stream = sys.stdin
            stream.reconfigure(errors="replace")
            return stream.readlines()
        with open(path, encoding="utf-8", errors="replace") as stream:
            return stream.readlines()
    except OSError as error:
        raise AlexError("cannot read the script %s: %s" % (path, error.strerror or error)) \
            from None


def run_script(args, stdout=None):
    stdout = stdout or sys.stdout
    lines = _read_script(args.script)
    lines = [line if line.endswith("\n") else line + "\n" for line in lines]
    trace = None
    if args.trace:
        try:
            trace = open(args.trace, "w", newline="")
        except OSError as error:
            raise AlexError("cannot write the trace %s: %s" % (
                args.trace, error.strerror or error)) from None
    try:
        firmware = getattr(args, "firmware", None)
        twin = make_twin(args.course, args.seed, args.params, args.structure, args.hold,
                         baud=args.baud, trace=trace, eeprom=getattr(args, "eeprom", None),
                         firmware=firmware, late=late_mode(args))
        port = SimTimePort(twin, grid_ms=CONTROL_PERIOD_MS, slot_ms=COMMAND_SLOT_MS)
        session = Session(port=port, heartbeat_s=0, boot_wait_s=0, timeout_s=1.0,
                          retries=1, auto_reconnect=False, session_id=SCRIPT_SESSION_ID)
        session.open()
        console = ScriptConsole(session, lines, SimClock(port, session), stdout,
                                brain=twin.brain, port=port)
        try:
            console.cmdloop(intro="")
        finally:
            try:
                session.close()
            except AlexError:
                if console._brain_failure() is None:
                    raise
        if console._brain_failure() is not None:    # in closing the session
            raise console._brain_failure()
        print("twin: %.2f s simulated on %s (seed %d)%s%s" % (
            twin.now_ms / 1000.0, twin.course.name, twin.seed,
            ", %d trace rows in %s" % (twin.trace_rows, args.trace) if trace else "",
            late_summary(twin.brain)), file=sys.stderr)
    finally:
        if trace is not None:
            trace.close()
    if console.bad_line:
        raise BadScriptLine(console.bad_line)
    return 1 if console.failures or getattr(twin.brain, "late_ticks", 0) else 0


def late_mode(args):
    """--late-ticks fail|count as FirmwareBrain's late= ("raise"|"count")."""
    return "count" if getattr(args, "late_ticks", None) == "count" else "raise"

