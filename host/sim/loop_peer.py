"""The twin inside this process, behind a pyserial loop:// port.

PeerLink runs a twin (host/sim/: the robot's brain on the plant) on a clock
thread, on the wall clock. attach_loop_peer() puts it behind a port opened
with serial_for_url("loop://"): what the host writes goes to the robot
instead of echoing back, and what the robot answers is what the host reads.
The URLs alextwin://[?course=NAME&seed=N&speed=X&hold=left|right&build=ID&
faults=RATE&fault_seed=N] and alexpeer:// (the same, on flat ground) do it
in one step, so anything that takes a port name (Session, `alex console`)
can talk to the twin with no pty at all.
"""
import queue
import threading
import time

import serial
from serial.urlhandler import protocol_loop

from shared.errors import AlexError

from host.sim.build import make_twin
from host.sim.realtime import MAX_SPEED, RealTimeTwin

if "host.sim" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("host.sim")

PEER_BUILD_ID = 0xA1E0_0001


class PeerLink:
    def __init__(self, deliver, build_id=PEER_BUILD_ID, to_peer_faults=None,
                 to_host_faults=None, tick_s=0.002, course="flat", seed=0, speed=1.0,
                 hold=None):
        self.deliver = deliver
        self.twin = make_twin(course, seed, hold=hold, build_id=build_id)
        self.realtime = RealTimeTwin(self.twin, speed)
        self.responder = self.twin.brain.robot
        self.to_peer_faults = to_peer_faults
        self.to_host_faults = to_host_faults
        self.tick_s = tick_s
        self._running = True
        self._thread = threading.Thread(target=self._clock, name="alex-loop-peer", daemon=True)
        self._thread.start()

    def from_host(self, data):
        if self.to_peer_faults is not None:
            data = self.to_peer_faults.apply(data)
        self.realtime.write(data)

    def _send(self, data):
        if data and self.to_host_faults is not None:
            data = self.to_host_faults.apply(data)
        if data:
            self.deliver(data)

    def _clock(self):
        while self._running:
            time.sleep(self.tick_s)
            self._send(self.realtime.advance())

    def reset_board(self):
        """Test hook: the board resets (all state lost, no HELLO seen)."""
        self.realtime.reset_board()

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
    """A pyserial loop:// port with the twin behind it."""
    port = serial.serial_for_url("loop://", timeout=timeout)
    attach_loop_peer(port, **options)
    return port


class LoopPeerSerial(protocol_loop.Serial):
    """The alexpeer:// URL handler (see host/sim/protocol_alexpeer.py)."""

    def from_url(self, url):
        from urllib.parse import parse_qs, urlsplit
        from host.link.faults import FaultInjector
        parts = urlsplit(url)
        if parts.scheme not in ("alexpeer", "alextwin"):
            raise serial.SerialException("expected alextwin://[?options], got %r" % url)
        options = {}
        faults = None
        fault_seed = 0
        try:
            for key, values in parse_qs(parts.query, True).items():
                value = values[0]
                if key == "build":
                    options["build_id"] = int(value, 0)
                elif key == "faults":
                    faults = float(value)
                elif key == "fault_seed":
                    fault_seed = int(value)
                elif key == "seed":
                    options["seed"] = int(value)
                elif key == "course":
                    options["course"] = value
                elif key == "speed":
                    options["speed"] = float(value)
                    if not 0 < options["speed"] <= MAX_SPEED:
                        raise ValueError("speed must be > 0 and at most %g (a console's "
                                         "heartbeat must reach the robot's watchdog)"
                                         % MAX_SPEED)
                elif key == "hold":
                    if value not in ("left", "right"):
                        raise ValueError("hold must be left or right")
                    options["hold"] = value
                else:
                    raise ValueError("unknown option %r (known: course, seed, speed, hold, "
                                     "build, faults, fault_seed)" % key)
        except ValueError as error:
            raise serial.SerialException("bad alexpeer:// URL %r: %s" % (url, error))
        if faults:
            options["to_peer_faults"] = FaultInjector.uniform(fault_seed, faults)
            options["to_host_faults"] = FaultInjector.uniform(fault_seed + 1, faults)
        self._peer_options = options

    def open(self):
        super().open()
        try:
            self.alex_peer = PeerLink(_queue_deliver(self), **self._peer_options)
        except AlexError as error:
            super().close()
            raise serial.SerialException("bad twin URL: %s" % error) from None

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
