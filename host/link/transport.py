"""The transport: the port (opened by URL, reopened after it vanished, or
handed in), framing on the way out, and a reader thread that decodes frames
on the way in and hands each to on_frame."""
import os
import threading

from shared.protocol import frame as framing
from shared.protocol import messages as m

from host.link.clock import WALL_CLOCK
from host.link.errors import LinkLost


READ_FAILURES_TO_LOSE = 3    # failed reads in a row that mean the port is gone
READ_RETRY_PAUSE_S = 0.02


def _read_failure(error):
    """The reason a link was lost, in one line: "read failed: <why>"."""
    text = (str(error).strip() or type(error).__name__).splitlines()[0]
    return text if text.startswith("read failed") else "read failed: " + text


def default_boot_wait_s(url):
    """An Uno resets when its port opens and sits in the bootloader ~1-2 s.
    A pty or a URL has no such boot."""
    if not isinstance(url, str) or "://" in url:
        return 0.0
    if os.path.realpath(url).startswith("/dev/pts/"):
        return 0.0
    return 2.0


# The alexpeer:// and alextwin:// URL handlers (the in-process twin) are a
# plugin pyserial imports by name when such a URL is opened: the link
# registers where they are, and imports nothing of the simulation itself.
URL_HANDLER_PACKAGE = "host.sim"


def open_url(url, baudrate):
    import serial
    if URL_HANDLER_PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(URL_HANDLER_PACKAGE)
    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=0.02, write_timeout=2)
    except (serial.SerialException, OSError, ValueError) as error:
        raise LinkLost("cannot open %s: %s (is the robot plugged in, and the "
                       "port name right?)" % (url, error)) from None


class Transport:
    def __init__(self, url, port, baudrate, boot_wait_s, on_frame, on_read_failed,
                 clock=WALL_CLOCK):
        self.url = url
        self.port = port
        self.owns_port = port is None
        self.clock = clock
        self.baudrate = baudrate
        self.boot_wait_s = default_boot_wait_s(url) if boot_wait_s is None else boot_wait_s
        self.decoder = framing.FrameDecoder()
        self._on_frame = on_frame
        self._on_read_failed = on_read_failed
        self._reader = None
        # Each open starts a new generation: a reader of an older one stops.
        self._generation = 0

    def open(self):
        if self.owns_port:
            self.port = open_url(self.url, self.baudrate)
            if self.boot_wait_s:
                self.clock.sleep(self.boot_wait_s)
        try:
            self.port.reset_input_buffer()
        except Exception:
            pass
        self.decoder.reset()
        self._generation += 1
        self._reader = threading.Thread(target=self._read_loop, args=(self._generation,),
                                        name="alex-reader", daemon=True)
        self._reader.start()

    def close(self):
        self._generation += 1
        port = self.port
        if port is not None:
            try:
                port.cancel_read()
            except Exception:
                pass
        reader = self._reader
        if reader and reader is not threading.current_thread():
            reader.join(timeout=1)
        self._reader = None
        if port is not None and self.owns_port:
            try:
                port.close()
            except Exception:
                pass
            self.port = None

    def reopen(self):
        """The port again, as after a USB cable was pulled and plugged back."""
        self.close()
        self.open()

    def write(self, data):
        self.port.write(data)

    @staticmethod
    def command_bytes(seq, spec, values):
        """A command frame led by 0x00, so whatever noise preceded it ends
        there and the command itself is never merged with it."""
        return b"\x00" + framing.encode_frame(m.COMMAND, seq, spec.msg_id, spec.pack(values))

    def _read_loop(self, generation):
        port = self.port
        failures = 0
        while generation == self._generation:
            try:
                waiting = port.in_waiting
                data = port.read(waiting if waiting > 0 else 1)
            except Exception as error:
                # One failed read is not yet a lost link: a pulled cable keeps
                # failing, so a few failures in a row are. (pyserial raises,
                # for one, on a port that reported data and then gave none; a
                # CI run once lost a pty link to a read failure we could not
                # reproduce.)
                failures += 1
                if failures < READ_FAILURES_TO_LOSE and generation == self._generation:
                    self.clock.sleep(READ_RETRY_PAUSE_S)
                    continue
                if generation == self._generation:
                    self._on_read_failed(_read_failure(error))
                return
            failures = 0
            if not data:
                continue
            for frame in self.decoder.feed(data):
                self._on_frame(frame)
