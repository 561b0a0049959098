"""A twin on a real pseudo-terminal: `alex twin --pty` (and `alex peer --pty`).

It prints the pty's path alone on the first line of stdout, then runs the
twin (host/sim/) on the wall clock, `speed` times faster if asked, and
answers the protocol until SIGINT or SIGTERM. Point anything at that path
as at a real Uno: `alex console /dev/pts/N`, Session("/dev/pts/N").

The robot's UART is the brain slot's (115200 baud, a 64-byte transmit
buffer: telemetry that would not fit is skipped and counted, replies wait),
so what comes out of the pty is paced as a real Uno's would be.
"""
import errno
import os
import select
import signal
import sys
import tty

from shared.errors import AlexError
from shared.protocol import messages as m

from host.sim.brain_slot import late_summary
from host.sim.realtime import RealTimeTwin

MAX_BACKLOG_BYTES = 8192  # what we keep while nobody reads the pty


class PtyPeer:
    def __init__(self, twin, speed=1.0, link=None, verbose=False, log=sys.stderr):
        try:
            self.master_fd, self.slave_fd = os.openpty()
        except OSError as error:
            raise AlexError("cannot open a pseudo-terminal: %s" % (error.strerror or error)) \
                from None
        tty.setraw(self.slave_fd)  # no echo, no line discipline: a byte pipe like a UART
        os.set_blocking(self.master_fd, False)
        self.path = os.ttyname(self.slave_fd)
        self.link = None
        if link:
            try:
                _make_link(self.path, link)
            except AlexError:
                self.close()
                raise
            self.link = link
        self.twin = twin
        self.realtime = RealTimeTwin(twin, speed)
        self.responder = twin.brain.robot
        self.backlog = bytearray()
        self.verbose = verbose
        self.log = log
        self.running = True
        if verbose:
            self.responder.on_command = self._log_command

    def _log_command(self, name, values, reply):
        print("peer: %s %s" % (name, " ".join(str(v) for v in values)), file=self.log, flush=True)

    def serve(self):
        while self.running:
            try:
                ready, _, _ = select.select([self.master_fd], [], [], 0.001)
            except InterruptedError:
                continue
            if ready:
                try:
                    data = os.read(self.master_fd, 4096)
                except BlockingIOError:
                    data = b""
                except OSError as error:
                    if error.errno != errno.EIO:
                        raise
                    data = b""
                if data:
                    self.realtime.write(data)
            self.backlog += self.realtime.advance()
            self._flush()

    def _flush(self):
        if not self.backlog:
            return
        try:
            written = os.write(self.master_fd, bytes(self.backlog))
        except (BlockingIOError, OSError):
            written = 0
        del self.backlog[:written]
        if len(self.backlog) > MAX_BACKLOG_BYTES:
            # Drop the oldest whole frames: a cut inside a frame would send its
            # tail, which the host would reject as a bad CRC.
            end = self.backlog.find(b"\x00", len(self.backlog) - MAX_BACKLOG_BYTES - 1)
            del self.backlog[:end + 1 if end >= 0 else len(self.backlog)]

    def close(self):
        if self.link:
            try:
                if os.path.islink(self.link) and os.readlink(self.link) == self.path:
                    os.unlink(self.link)
            except OSError:
                pass
        for fd in (self.master_fd, self.slave_fd):
            try:
                os.close(fd)
            except OSError:
                pass


def _make_link(target, link):
    """Points the symlink `link` at target. Only a symlink already there (say,
    one a previous peer left) is replaced: anything else is refused, so a
    mistyped --link never deletes a file."""
    if os.path.lexists(link) and not os.path.islink(link):
        kind = "directory" if os.path.isdir(link) else "file"
        raise AlexError("--link %s: a %s is there, and only a symlink would be replaced; "
                        "remove it or choose another path" % (link, kind))
    try:
        if os.path.islink(link):
            os.unlink(link)
        os.symlink(target, link)
    except OSError as error:
        raise AlexError("--link %s: cannot make the symlink: %s (check the directory exists "
                        "and is writable)" % (link, error.strerror or error)) from None


def run_pty_twin(twin, args, who="twin"):
    peer = PtyPeer(twin, speed=getattr(args, "speed", 1.0), link=args.link,
                   verbose=args.verbose)

    def stop(signum, frame):
        peer.running = False

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    print(peer.path, flush=True)
    if args.verbose:
        print("%s: serving protocol v%d on %s (SIGINT or SIGTERM stops)" % (
            who, m.PROTOCOL_VERSION, peer.path), file=sys.stderr, flush=True)
    try:
        peer.serve()
    except OSError as error:
        raise AlexError("the pty %s failed: %s" % (peer.path, error.strerror or error)) from None
    finally:
        peer.close()
    late = getattr(twin.brain, "late_ticks", None)     # the firmware's lockstep (--firmware)
    if args.verbose or late is not None:
        print("%s: stopped after %.1f s of simulated time%s" % (
            who, twin.now_ms / 1000.0, late_summary(twin.brain)), file=sys.stderr, flush=True)
    return 1 if late else 0
