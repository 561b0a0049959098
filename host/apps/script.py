"""`alex twin --script`: the real console and Session, on simulated time.

The script is read whole first (a missing file is an error before anything
runs). Each line goes to the console exactly as `alex console --script`
would send it; the twin advances only while a command waits for its reply
and through `wait` and `sleep`, so the run is as fast as the CPU allows and
the same script, course and seed give the same trace, byte for byte.
A line that is not a command stops the run: its line number, exit 2.
A refused command (a NACK) is reported with its line number and the run
goes on; the exit code is then 1. With --firmware, a late control tick
(host/sim/avr/firmware_brain.py LateTickError) ends the run with its twin time
and cause (exit 2); with --late-ticks count it is counted instead, the count
is in the summary line and the exit code is 1.
"""
import io
import sys

from shared.drive.config import CONTROL_PERIOD_MS
from shared.errors import AlexError

from device.files import read_small_file, read_small_stream

from host.console import Console
from host.link.session import Session
from host.output_path import OutputPathError, check_output_path, open_output
from host.sim.brain_slot import late_summary
from host.sim.build import make_twin
from host.sim.courses import COURSE_NAMES
from host.sim.sim_port import SimClock, SimTimePort

MAX_SCRIPT_BYTES = 1 << 20  # a script of console commands: more is the wrong file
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
    def __init__(self, session, lines, clock, stdout, brain=None, port=None, trace=None):
        super().__init__(session, echo=True, stdin=io.StringIO("".join(lines)),
                         stdout=stdout, clock=clock)
        self.prompt = ""
        self.line_number = 0
        self.bad_line = None
        self.brain = brain
        self.port = port
        self.trace = trace

    def _brain_failure(self):
        return getattr(self.brain, "failure", None)

    def run_failure(self):
        """What ends the run by name: the co-simulation broke, or the trace
        cannot be written."""
        return self._brain_failure() or getattr(self.trace, "failure", None)

    def onecmd(self, line):
        stop = super().onecmd(line)
        failure = self.run_failure()
        if failure is not None:     # the run is over, by name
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


class TraceFile:
    """The --trace file as the twin writes it: a write that fails (a full
    disk, /dev/full) stops the trace and is kept as .failure, a named error
    that ends the run after that script line (exit 2), never a traceback."""

    def __init__(self, stream, path):
        self.stream = stream
        self.path = path
        self.failure = None

    def _failed(self, error):
        if self.failure is None:
            self.failure = OutputPathError("cannot write the trace %s: %s" % (
                self.path, error.strerror or error))
        try:
            self.stream.close()
        except OSError:
            pass

    def write(self, text):
        if self.failure is not None:
            return
        try:
            self.stream.write(text)
        except OSError as error:
            self._failed(error)

    def close(self):
        if self.failure is None and not self.stream.closed:
            try:
                self.stream.close()
            except OSError as error:
                self._failed(error)


def _read_script(path):
    """The script's lines, read whole and bounded (device.files, as every
    small input): /dev/zero or a huge file is refused, not read until memory
    runs out. A byte that is not UTF-8 becomes U+FFFD: that line is then a
    bad command with its number."""
    try:
        if path == "-":
            stream = getattr(sys.stdin, "buffer", sys.stdin)
            data = read_small_stream(stream, "script", MAX_SCRIPT_BYTES)
        else:
            data = read_small_file(path, "script", MAX_SCRIPT_BYTES)
    except OSError as error:
        raise AlexError("cannot read the script %s: %s" % (
            "from stdin" if path == "-" else path, error.strerror or error)) from None
    text = data.decode("utf-8", errors="replace") if isinstance(data, bytes) else data
    return io.StringIO(text, newline=None).readlines()


def twin_inputs(args):
    """(option, path) of every file `alex twin` reads: no output may be one."""
    course = getattr(args, "course", None)
    return [("--script", getattr(args, "script", None)),
            ("--params", getattr(args, "params", None)),
            ("--course", course if course not in COURSE_NAMES else None),
            ("--eeprom", getattr(args, "eeprom", None)),
            ("--firmware", getattr(args, "firmware", None))]


def run_script(args, stdout=None):
    """Checks the trace's path first, reads and checks every input (the
    script, the parameters, the course, the EEPROM file, the ELF), and only
    then opens the trace: a bad input leaves an existing file as it was."""
    stdout = stdout or sys.stdout
    if args.trace:
        check_output_path(args.trace, "--trace", inputs=twin_inputs(args),
                          force=bool(getattr(args, "force", False)), label="the trace",
                          example="trace.csv")
    lines = _read_script(args.script)
    lines = [line if line.endswith("\n") else line + "\n" for line in lines]
    firmware = getattr(args, "firmware", None)
    twin = make_twin(args.course, args.seed, args.params, args.structure, args.hold,
                     baud=args.baud, eeprom=getattr(args, "eeprom", None),
                     firmware=firmware, late=late_mode(args))
    trace = None
    if args.trace:
        trace = TraceFile(open_output(args.trace, "--trace", "w", label="the trace",
                                      newline=""), args.trace)
        twin.attach_trace(trace)
    try:
        port = SimTimePort(twin, grid_ms=CONTROL_PERIOD_MS, slot_ms=COMMAND_SLOT_MS)
        session = Session(port=port, heartbeat_s=0, boot_wait_s=0, timeout_s=1.0,
                          retries=1, auto_reconnect=False, session_id=SCRIPT_SESSION_ID)
        session.open()
        console = ScriptConsole(session, lines, SimClock(port, session), stdout,
                                brain=twin.brain, port=port, trace=trace)
        try:
            console.cmdloop(intro="")
        finally:
            try:
                session.close()
            except AlexError:
                if console.run_failure() is None:
                    raise
        if console.run_failure() is not None:    # in closing the session
            raise console.run_failure()
        if trace is not None:
            trace.close()
            if trace.failure is not None:
                raise trace.failure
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

