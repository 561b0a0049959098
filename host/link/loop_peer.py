"""The stand-in peer inside this process, behind a pyserial loop:// port.

PeerLink runs a shared.protocol Responder (with the physics-free IdealDrive)
on a clock thread. attach_loop_peer() puts it behind a port opened with
serial_for_url("loop://"): what the host writes goes to the peer instead of
echoing back, and what the peer answers is what the host reads. The URL
alexpeer://[?slip=TICKS_PER_S&build=ID&faults=RATE&seed=N] does the same in
one step, so anything that takes a port name (Session, `alex console`)
can talk to the peer with no pty at all.
"""
import queue
import threading
import time

import serial
from serial.urlhandler import protocol_loop

from shared.protocol.ideal_drive import IdealDrive
from shared.protocol.link_state import Responder

if "host.link" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("host.link")

PEER_BUILD_ID = 0xA1E0_0001


class PeerLink:
    def __init__(self, deliver, slip_ticks_per_s=0, build_id=PEER_BUILD_ID,
                 to_peer_faults=None, to_host_faults=None, tick_s=0.002):
        self.deliver = deliver
        self.responder = Responder(IdealDrive(slip_ticks_per_s), build_id=build_id,
                                   boot_ms=self.now_ms())
        self.to_peer_faults = to_peer_faults
        self.to_host_faults = to_host_faults
        self.tick_s = tick_s
        self.lock = threading.Lock()
        self._running = True
        self._thread = threading.Thread(target=self._clock, name="alex-loop-peer", daemon=True)
        self._thread.start()

    @staticmethod
    def now_ms():
        return int(time.monotonic() * 1000)

    def from_host(self, data):
        # Delivered under the lock too: the clock thread's telemetry and this
        # reply are put into the port byte by byte, and two threads doing that
        # at once interleaved their bytes (a reply lost to a CRC error, seen
        # about once per 16,000 PINGs with telemetry at 500 Hz).
        with self.lock:
            if self.to_peer_faults is not None:
                data = self.to_peer_faults.apply(data)
            out = self.responder.receive(data, self.now_ms())
            self._send(out)

    def _send(self, data):
        if data and self.to_host_faults is not None:
            data = self.to_host_faults.apply(data)
        if data:
            self.deliver(data)

    def _clock(self):
        while self._running:
            time.sleep(self.tick_s)
            with self.lock:
                out = bytes(self.responder.tick(self.now_ms()))  # a view: copy it under the lock
                self._send(out)

    def reset_board(self):
        """Test hook: the board resets (all state lost, no HELLO seen)."""
        with self.lock:
            self.responder.power_on(self.now_ms())

    def close(self):
        self._running = False
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=1)


def _queue_deliver(port):
    def deliver(data):
        for i in range(len(data)):
            try:
                port.queue.put_nowait(data[i:i + 1])
            except queue.Full:  # nobody reads: bytes are lost, as on a UART
                return
    return deliver


def attach_loop_peer(port, **options):
    """Puts a PeerLink behind an open pyserial loop:// port; returns the PeerLink."""
    peer = PeerLink(_queue_deliver(port), **options)
    port.write = lambda data: (peer.from_host(bytes(data)), len(data))[1]
    port.alex_peer = peer
    return peer


def open_loop_peer(timeout=0.02, **options):
    """A pyserial loop:// port with the stand-in peer behind it."""
    port = serial.serial_for_url("loop://", timeout=timeout)
    attach_loop_peer(port, **options)
    return port


class LoopPeerSerial(protocol_loop.Serial):
    """The alexpeer:// URL handler (see host/link/protocol_alexpeer.py)."""

    def from_url(self, url):
        from urllib.parse import parse_qs, urlsplit
        from host.link.faults import FaultInjector
        parts = urlsplit(url)
        if parts.scheme != "alexpeer":
            raise serial.SerialException("expected alexpeer://[?options], got %r" % url)
        options = {}
        faults = None
        seed = 0
        try:
            for key, values in parse_qs(parts.query, True).items():
                value = values[0]
                if key == "slip":
                    options["slip_ticks_per_s"] = float(value)
                elif key == "build":
                    options["build_id"] = int(value, 0)
                elif key == "faults":
                    faults = float(value)
                elif key == "seed":
                    seed = int(value)
                else:
                    raise ValueError("unknown option %r (known: slip, build, faults, seed)" % key)
        except ValueError as error:
            raise serial.SerialException("bad alexpeer:// URL %r: %s" % (url, error))
        if faults:
            options["to_peer_faults"] = FaultInjector.uniform(seed, faults)
            options["to_host_faults"] = FaultInjector.uniform(seed + 1, faults)
        self._peer_options = options

    def open(self):
        super().open()
        self.alex_peer = PeerLink(_queue_deliver(self), **self._peer_options)

    def write(self, data):
        if not self.is_open:
            raise serial.PortNotOpenError()
        self.alex_peer.from_host(bytes(data))
        return len(data)

    def close(self):
        peer = getattr(self, "alex_peer", None)
        if peer is not None:
            peer.close()
        super().close()
