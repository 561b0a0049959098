"""`alex peer --pty`: the stand-in robot on a real pseudo-terminal.

It prints the pty's path alone on the first line of stdout, then answers the
protocol (shared.protocol.link_state with the physics-free IdealDrive) until
SIGINT or SIGTERM. Point anything at that path as at a real Uno:
`alex console /dev/pts/N`, Session("/dev/pts/N").

--baud N paces what the peer sends to N/10 bytes per second, with a 64-byte
transmit buffer like the Uno's: telemetry that would not fit is skipped and
counted, replies wait. Without it the pty runs as fast as the CPU allows.
"""
import errno
import os
import select
import signal
import sys
import time
import tty

from shared.errors import AlexError
from shared.protocol import messages as m
from shared.protocol.ideal_drive import IdealDrive
from shared.protocol.link_state import Responder

UNO_TX_BUFFER_BYTES = 64
MAX_BACKLOG_BYTES = 8192  # unpaced: what we keep while nobody reads the pty


class PtyPeer:
    def __init__(self, slip_ticks_per_s=0, build_id=0xA1E00001, baud=None, link=None,
                 verbose=False, log=sys.stderr):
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
        self.responder = Responder(IdealDrive(slip_ticks_per_s), build_id=build_id,
                                   boot_ms=self.now_ms())
        self.baud = baud
        self.backlog = bytearray()
        self._sent_bytes = 0
        self._pace_start = time.monotonic()
        self.verbose = verbose
        self.log = log
        self.running = True
        if verbose:
            self.responder.on_command = self._log_command

    @staticmethod
    def now_ms():
        return int(time.monotonic() * 1000)

    def _log_command(self, name, values, reply):
        print("peer: %s %s" % (name, " ".join(str(v) for v in values)), file=self.log, flush=True)

    def tx_room(self):
        if self.baud is None:
            return None
        return max(0, UNO_TX_BUFFER_BYTES - len(self.backlog))

    def serve(self):
        while self.running:
            try:
                ready, _, _ = select.select([self.master_fd], [], [], 0.001)
            except InterruptedError:
                continue
            now = self.now_ms()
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
                    self._queue(self.responder.receive(data, now))
            self._queue(self.responder.tick(now, self.tx_room()))
            self._flush()

    def _queue(self, data):
        if data and not self.backlog:  # the UART starts sending now, not earlier
            self._pace_start = time.monotonic()
            self._sent_bytes = 0
        self.backlog += data

    def _flush(self):
        if not self.backlog:
            return
        count = len(self.backlog)
        if self.baud is not None:
            allowed = int((time.monotonic() - self._pace_start) * self.baud / 10) - self._sent_bytes
            count = min(count, max(0, allowed))
        if count:
            try:
                written = os.write(self.master_fd, bytes(self.backlog[:count]))
            except (BlockingIOError, OSError):
                written = 0
            del self.backlog[:written]
            self._sent_bytes += written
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


def run_pty_peer(args):
    peer = PtyPeer(slip_ticks_per_s=args.slip_ticks_per_s, build_id=args.build_id,
                   baud=args.baud, link=args.link, verbose=args.verbose)

    def stop(signum, frame):
        peer.running = False

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    print(peer.path, flush=True)
    if args.verbose:
        print("peer: serving protocol v%d on %s (SIGINT or SIGTERM stops)" % (
            m.PROTOCOL_VERSION, peer.path), file=sys.stderr, flush=True)
    try:
        peer.serve()
    except OSError as error:
        raise AlexError("the pty %s failed: %s" % (peer.path, error.strerror or error)) from None
    finally:
        peer.close()
    if args.verbose:
        print("peer: stopped", file=sys.stderr, flush=True)
    return 0
