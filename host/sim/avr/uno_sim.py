"""An ATmega328P at 16 MHz in simavr, driven step by step: UnoSim.

A ctypes face on tools/uno_sim/build/libuno_sim.so (tools/uno_sim/uno_sim.c,
over Debian's libsimavr), built with make on first use. The caller owns time:
run() advances the AVR by a number of cycles and returns, never waiting in
wall-clock time, so a plant model can step it in lockstep. Between runs the
caller reads pins and timer registers, queues input pin changes at given
cycles of the next run (encoder edges spread over a step), moves UART0 bytes
through the instance's own queues, and reads the edges of marker pins (cycles
per marked interval) and the stack's high-water mark (the RAM above static data
is painted at load and at every reset). Its EEPROM can be read and set from
outside, the firmware's byte writes are logged with their cycles, and a write
can be made to last as on the part (set_eeprom_write_cycles). Any number of
instances can exist at once in one process.

    with UnoSim("firmware_arduino/build/alex.elf") as sim:
        sim.add_marker("PC0")
        sim.run_ms(1000)
        print(marker_intervals(sim.marker_edges(), 0), sim.stack())
"""
import ctypes
import fcntl
import os
import shutil
import struct
import subprocess
import time
from pathlib import Path

from shared.errors import AlexError

REPO_ROOT = Path(__file__).resolve().parents[3]
HARNESS_DIR = REPO_ROOT / "tools" / "uno_sim"
LIBRARY = HARNESS_DIR / "build" / "libuno_sim.so"
SIMAVR_HEADER = Path("/usr/include/simavr/sim_avr.h")
INSTALL_HINT = "apt-get install simavr libsimavr-dev"

FREQUENCY_HZ = 16_000_000
CYCLES_PER_MS = FREQUENCY_HZ // 1000
STOP_REASONS = ("done", "crashed", "sleeping")
DATA_OFFSET = 0x800000          # avr-gcc's offset of data-space symbols
PORTS = "BCD"
PAINT_PATTERN = 0xA5
BUILD_TIMEOUT_S = 120
# Data-space addresses (ATmega328P datasheet, "Register Summary") of what sets
# the PWM duty; 16-bit ones are read low byte first.
TIMER_REGISTERS = {
    "TCCR0A": (0x44, 1), "TCCR0B": (0x45, 1), "OCR0A": (0x47, 1), "OCR0B": (0x48, 1),
    "TCCR1A": (0x80, 1), "TCCR1B": (0x81, 1), "ICR1": (0x86, 2), "OCR1A": (0x88, 2),
    "OCR1B": (0x8A, 2),
    "TCCR2A": (0xB0, 1), "TCCR2B": (0xB1, 1), "OCR2A": (0xB3, 1), "OCR2B": (0xB4, 1),
}
EM_AVR = 83
_CHUNK = 4096                   # bytes or edges taken from the harness per call
EEPROM_BYTES = 1024
EEPROM_WRITE_CYCLES = 3400 * FREQUENCY_HZ // 1_000_000   # a byte write on the part: ~3.4 ms


class UnoSimError(AlexError):
    """The simulated Uno cannot start or was asked for something it has not."""


class SimavrUnavailable(UnoSimError):
    """libsimavr (or the harness built on it) is missing or does not build."""


class ElfError(UnoSimError):
    """The firmware file is missing, not an ELF, or not for an AVR."""


def check_avr_elf(path):
    """The path, if it names a 32-bit little-endian AVR ELF; an ElfError if not."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(52)
    except FileNotFoundError:
        raise ElfError("%s: no such file (the sketch's ELF comes from "
                       "`make -C firmware_arduino`)" % path) from None
    except IsADirectoryError:
        raise ElfError("%s is a directory, not an ELF file" % path) from None
    except OSError as error:
        raise ElfError("cannot read %s: %s" % (path, error.strerror or error)) from None
    if len(head) < 52 or head[:4] != b"\x7fELF":
        raise ElfError("%s is not an ELF file (give the .elf that avr-gcc links, "
                       "not a .hex or a source)" % path)
    machine = struct.unpack_from("<H", head, 18)[0]
    if head[4] != 1 or head[5] != 1 or machine != EM_AVR:
        raise ElfError("%s is an ELF for another machine (e_machine %d), not an AVR: "
                       "build it with avr-gcc -mmcu=atmega328p" % (path, machine))
    return path


def _library_is_stale():
    if not LIBRARY.exists():
        return True
    built = LIBRARY.stat().st_mtime
    return any(p.stat().st_mtime > built for p in (HARNESS_DIR / "uno_sim.c",
                                                   HARNESS_DIR / "Makefile"))


def build_library():
    """Builds libuno_sim.so with make when it is missing or older than its
    source; one build at a time across processes (a lock file)."""
    if not _library_is_stale():
        return LIBRARY
    if not SIMAVR_HEADER.exists():
        raise SimavrUnavailable("libsimavr's headers are missing (%s): %s"
                                % (SIMAVR_HEADER, INSTALL_HINT))
    make = shutil.which("make")
    if not make:
        raise SimavrUnavailable("make is missing (apt-get install make), so the harness "
                                "cannot be built: then run `make -C tools/uno_sim`")
    LIBRARY.parent.mkdir(parents=True, exist_ok=True)
    with open(LIBRARY.parent / ".build.lock", "w") as lock:
        deadline = time.monotonic() + BUILD_TIMEOUT_S
        while True:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise SimavrUnavailable("another build of %s held its lock for %d s"
                                            % (LIBRARY, BUILD_TIMEOUT_S)) from None
                time.sleep(0.05)
        if not _library_is_stale():
            return LIBRARY
        try:
            done = subprocess.run([make, "-C", str(HARNESS_DIR)], capture_output=True,
                                  text=True, timeout=BUILD_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise SimavrUnavailable("`make -C tools/uno_sim` took over %d s"
                                    % BUILD_TIMEOUT_S) from None
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-3:]
        raise SimavrUnavailable("`make -C %s` failed (%s; is %s done?): %s"
                                % (HARNESS_DIR, "exit %d" % done.returncode, INSTALL_HINT,
                                   " | ".join(tail)))
    return LIBRARY


_lib = None


def _load():
    global _lib
    if _lib is not None:
        return _lib
    path = build_library()
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as error:
        raise SimavrUnavailable("cannot load %s (%s): %s, then `make -C tools/uno_sim`"
                                % (path, error, INSTALL_HINT)) from None
    p, u8, u16, u32, u64 = (ctypes.c_void_p, ctypes.c_uint8, ctypes.c_uint16, ctypes.c_uint32,
                            ctypes.c_uint64)
    buf = ctypes.c_char_p
    signatures = {
        "uno_sim_new": (p, [buf, u16, u8, ctypes.c_char_p, u32]),
        "uno_sim_free": (None, [p]),
        "uno_sim_reset": (None, [p]),
        "uno_sim_run_until": (ctypes.c_int, [p, u64]),
        "uno_sim_cycle": (u64, [p]),
        "uno_sim_target_cycle": (u64, [p]),
        "uno_sim_ramend": (u16, [p]),
        "uno_sim_state": (ctypes.c_int, [p]),
        "uno_sim_pc": (u32, [p]),
        "uno_sim_resets": (u32, [p]),
        "uno_sim_harness_resets": (u32, [p]),
        "uno_sim_read": (ctypes.c_int, [p, u16, ctypes.c_void_p, u16]),
        "uno_sim_write": (ctypes.c_int, [p, u16, ctypes.c_void_p, u16]),
        "uno_sim_port_levels": (u8, [p, u8]),
        "uno_sim_pin_at": (ctypes.c_int, [p, u8, u8, u8, u64]),
        "uno_sim_pending_pin_events": (u32, [p]),
        "uno_sim_uart_send": (u32, [p, ctypes.c_void_p, u32]),
        "uno_sim_uart_pending": (u32, [p]),
        "uno_sim_uart_discard": (u32, [p]),
        "uno_sim_uart_receive": (u32, [p, ctypes.c_void_p, ctypes.c_void_p, u32]),
        "uno_sim_uart_dropped": (u32, [p]),
        "uno_sim_marker_add": (ctypes.c_int, [p, u8, u8]),
        "uno_sim_marker_edges": (u32, [p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                       u32]),
        "uno_sim_marker_dropped": (u32, [p]),
        "uno_sim_paint_from": (u16, [p]),
        "uno_sim_stack_low": (u16, [p]),
        "uno_sim_log": (ctypes.c_char_p, [p]),
        "uno_sim_symbol": (ctypes.c_int64, [p, ctypes.c_char_p]),
        "uno_sim_eeprom_read": (ctypes.c_int, [p, u16, ctypes.c_void_p, u16]),
        "uno_sim_eeprom_write": (ctypes.c_int, [p, u16, ctypes.c_void_p, u16]),
        "uno_sim_eeprom_write_cycles": (None, [p, u32]),
        "uno_sim_eeprom_writes": (u32, [p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                        ctypes.c_void_p, u32]),
        "uno_sim_eeprom_writes_dropped": (u32, [p]),
    }
    for name, (restype, argtypes) in signatures.items():
        function = getattr(lib, name)
        function.restype = restype
        function.argtypes = argtypes
    _lib = lib
    return lib


def parse_pin(name):
    """(port index, bit) of "PB5", "PC0", "PD2", or Arduino "D13", "A0"."""
    text = str(name).strip().upper()
    if len(text) == 3 and text[0] == "P" and text[1] in PORTS and text[2] in "01234567":
        return PORTS.index(text[1]), int(text[2])
    if text[:1] in ("D", "A") and text[1:].isdigit():
        number = int(text[1:])
        if text[0] == "D" and number <= 7:
            return 2, number
        if text[0] == "D" and number <= 13:
            return 0, number - 8
        if text[0] == "A" and number <= 5:
            return 1, number
    raise UnoSimError("unknown pin %r: give PB0-PB7, PC0-PC7, PD0-PD7, D0-D13 or A0-A5" % name)


class UnoSim:
    """One simulated ATmega328P with an ELF loaded and reset."""

    def __init__(self, elf, paint_pattern=PAINT_PATTERN):
        self.elf = check_avr_elf(elf)
        self._lib = _load()
        error = ctypes.create_string_buffer(512)
        self._sim = self._lib.uno_sim_new(os.fsencode(self.elf), 0, paint_pattern, error,
                                          len(error))
        if not self._sim:
            raise ElfError("cannot load %s into simavr: %s"
                           % (self.elf, error.value.decode(errors="replace").strip()))
        self.ramend = self._lib.uno_sim_ramend(self._sim)
        self.markers = []
        # buffers for the per-step reads, made once: a lockstep run makes
        # thousands of these calls a simulated second
        self._bytes = ctypes.create_string_buffer(_CHUNK)
        self._stamps = (ctypes.c_uint64 * _CHUNK)()
        self._markers = (ctypes.c_uint8 * _CHUNK)()
        self._levels = (ctypes.c_uint8 * _CHUNK)()

    # -- life ---------------------------------------------------------------
    def close(self):
        if getattr(self, "_sim", None):
            self._lib.uno_sim_free(self._sim)
            self._sim = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        self.close()

    def _handle(self):
        if not self._sim:
            raise UnoSimError("this UnoSim is closed")
        return self._sim

    def reset(self):
        """A reset as the RESET pin gives: registers cleared, RAM kept (and
        repainted above static data), PC 0; the cycle counter runs on."""
        self._lib.uno_sim_reset(self._handle())

    # -- time ---------------------------------------------------------------
    @property
    def cycle(self):
        return self._lib.uno_sim_cycle(self._handle())

    @property
    def target_cycle(self):
        """Where the last run aimed: the start of the next one. Runs are laid
        end to end on this, so an instruction's overshoot never accumulates."""
        return self._lib.uno_sim_target_cycle(self._handle())

    def run_until(self, cycle):
        """Runs to the absolute cycle; 'done', 'crashed', or 'sleeping' (asleep
        with interrupts off, so only a reset wakes it)."""
        return STOP_REASONS[self._lib.uno_sim_run_until(self._handle(), int(cycle))]

    def run(self, cycles):
        return self.run_until(self.target_cycle + int(cycles))

    def run_ms(self, ms):
        return self.run(int(ms * CYCLES_PER_MS))

    @property
    def pc(self):
        return self._lib.uno_sim_pc(self._handle())

    @property
    def resets(self):
        """Resets since load, the harness's and the watchdog's."""
        return self._lib.uno_sim_resets(self._handle())

    @property
    def harness_resets(self):
        return self._lib.uno_sim_harness_resets(self._handle())

    @property
    def log(self):
        """What simavr logged for this instance (errors and warnings)."""
        return self._lib.uno_sim_log(self._handle()).decode(errors="replace")

    # -- memory ---------------------------------------------------------------
    def read(self, address, count=1):
        out = ctypes.create_string_buffer(count)
        if self._lib.uno_sim_read(self._handle(), address, out, count) != 0:
            raise UnoSimError("data-space read of %d B at 0x%04x is past RAMEND 0x%04x"
                              % (count, address, self.ramend))
        return out.raw

    def read_int(self, address, size, signed=False):
        return int.from_bytes(self.read(address, size), "little", signed=signed)

    def write(self, address, data):
        data = bytes(data)
        if self._lib.uno_sim_write(self._handle(), address, data, len(data)) != 0:
            raise UnoSimError("SRAM write of %d B at 0x%04x is outside 0x0100-0x%04x"
                              % (len(data), address, self.ramend))

    def symbol(self, name):
        """A data symbol's address in the data space (or a code symbol's byte
        address in flash); an UnoSimError if the ELF has no such symbol."""
        value = self._lib.uno_sim_symbol(self._handle(), name.encode())
        if value < 0:
            raise UnoSimError("%s has no symbol %r" % (self.elf, name))
        return value - DATA_OFFSET if value >= DATA_OFFSET else value

    # -- EEPROM ---------------------------------------------------------------------
    def eeprom_read(self, address=0, count=EEPROM_BYTES):
        """The EEPROM's cells, read from outside (no cycle passes)."""
        out = ctypes.create_string_buffer(count)
        if self._lib.uno_sim_eeprom_read(self._handle(), address, out, count) != 0:
            raise UnoSimError("EEPROM read of %d B at 0x%04x is past its %d B"
                              % (count, address, EEPROM_BYTES))
        return out.raw

    def eeprom_write(self, address, data):
        """Sets EEPROM cells from outside (what a programmer or a torn write leaves)."""
        data = bytes(data)
        if self._lib.uno_sim_eeprom_write(self._handle(), address, data, len(data)) != 0:
            raise UnoSimError("EEPROM write of %d B at 0x%04x is past its %d B"
                              % (len(data), address, EEPROM_BYTES))

    def set_eeprom_write_cycles(self, cycles=EEPROM_WRITE_CYCLES):
        """Makes each EEPROM byte write keep EEPE set for this many cycles, as the
        part's ~3.4 ms do (simavr 1.6 completes a write at once: 0, the default)."""
        self._lib.uno_sim_eeprom_write_cycles(self._handle(), int(cycles))

    def eeprom_writes(self):
        """The byte writes the firmware started since the last call:
        (cycle, address, old value, new value), the value stored at that cycle."""
        out = []
        cycles = (ctypes.c_uint64 * _CHUNK)()
        addresses = (ctypes.c_uint16 * _CHUNK)()
        olds = (ctypes.c_uint8 * _CHUNK)()
        news = (ctypes.c_uint8 * _CHUNK)()
        while True:
            n = self._lib.uno_sim_eeprom_writes(self._handle(), cycles, addresses, olds, news,
                                                _CHUNK)
            out.extend(zip(cycles[:n], addresses[:n], olds[:n], news[:n]))
            if n < _CHUNK:
                break
        if self._lib.uno_sim_eeprom_writes_dropped(self._handle()):
            raise UnoSimError("EEPROM writes were lost from the log: read eeprom_writes() "
                              "at least every 4,096 writes")
        return out

    # -- pins and timers --------------------------------------------------------
    def port(self, letter):
        """The 8 pin levels of port B, C or D: outputs as driven, inputs as read."""
        letter = letter.upper()
        if letter not in PORTS:
            raise UnoSimError("port %r: the ATmega328P has ports B, C and D" % letter)
        return self._lib.uno_sim_port_levels(self._handle(), PORTS.index(letter))

    def pin(self, name):
        port, bit = parse_pin(name)
        return (self.port(PORTS[port]) >> bit) & 1

    def timers(self):
        """The registers that set each timer's mode and PWM duty, by name."""
        return {name: self.read_int(address, size)
                for name, (address, size) in TIMER_REGISTERS.items()}

    def drive(self, pin, level, at_cycle=None):
        """Drives an input pin to level, now or at an absolute cycle (applied
        inside the run that reaches it; a cycle already passed: at once)."""
        port, bit = parse_pin(pin)
        cycle = 0 if at_cycle is None else int(at_cycle)
        result = self._lib.uno_sim_pin_at(self._handle(), port, bit, 1 if level else 0, cycle)
        if result == -1:
            raise UnoSimError("the queue of timed pin changes is full (4096): run the AVR "
                              "past some of them first")

    @property
    def pending_pin_changes(self):
        return self._lib.uno_sim_pending_pin_events(self._handle())

    # -- UART0 ----------------------------------------------------------------
    def uart_send(self, data):
        """Queues bytes for the AVR's receiver (fed at the firmware's baud rate,
        only while simavr's UART can take them); returns how many fit."""
        data = bytes(data)
        return self._lib.uno_sim_uart_send(self._handle(), data, len(data))

    @property
    def uart_pending(self):
        """Bytes queued for the AVR, not yet handed to its UART. They wait
        while its receiver is off (after a reset, before the firmware enables
        it), where a real line would lose them: uart_discard() does that."""
        return self._lib.uno_sim_uart_pending(self._handle())

    def uart_discard(self):
        """Drops the bytes not yet handed to the AVR; returns how many."""
        return self._lib.uno_sim_uart_discard(self._handle())

    def uart_receive(self):
        """Every byte the AVR has sent since the last call."""
        chunks = []
        while True:
            n = self._lib.uno_sim_uart_receive(self._handle(), self._bytes, None, _CHUNK)
            chunks.append(self._bytes.raw[:n])
            if n < _CHUNK:
                return b"".join(chunks)

    def uart_receive_stamped(self):
        """The same, with the cycle at which the firmware wrote each byte to
        UDR0: a list of (cycle, byte). The byte then takes 10 bit times on the
        wire, so a host sees it complete that much later."""
        out = []
        while True:
            n = self._lib.uno_sim_uart_receive(self._handle(), self._bytes, self._stamps, _CHUNK)
            out.extend(zip(self._stamps[:n], self._bytes.raw[:n]))
            if n < _CHUNK:
                return out

    @property
    def uart_dropped(self):
        """Bytes the AVR sent that did not fit the queue (not read for too long)."""
        return self._lib.uno_sim_uart_dropped(self._handle())

    # -- markers and stack --------------------------------------------------------
    def add_marker(self, pin):
        """Logs the cycle of each edge of a pin; returns its marker index."""
        port, bit = parse_pin(pin)
        index = self._lib.uno_sim_marker_add(self._handle(), port, bit)
        if index < 0:
            raise UnoSimError("at most 8 marker pins")
        self.markers.append(pin)
        return index

    def marker_edges(self):
        """The edges logged since the last call: (cycle, marker index, level)."""
        edges = []
        while True:
            n = self._lib.uno_sim_marker_edges(self._handle(), self._stamps, self._markers,
                                               self._levels, _CHUNK)
            edges.extend(zip(self._stamps[:n], self._markers[:n], self._levels[:n]))
            if n < _CHUNK:
                break
        dropped = self._lib.uno_sim_marker_dropped(self._handle())
        if dropped:
            raise UnoSimError("%d marker edges were lost: read marker_edges() at least "
                              "every 65,536 edges" % dropped)
        return edges

    def stack(self):
        """The stack's high-water mark since load: the lowest address it wrote,
        the bytes it used below RAMEND and the untouched headroom above static RAM."""
        paint_from = self._lib.uno_sim_paint_from(self._handle())
        low = self._lib.uno_sim_stack_low(self._handle())
        return {"static_end": paint_from, "stack_low": low,
                "stack_used_bytes": self.ramend + 1 - low,
                "stack_headroom_bytes": low - paint_from}


def marker_pulses(edges, marker=0):
    """(rise, fall) cycles of each high pulse of a marker."""
    out = []
    rise = None
    for cycle, index, level in edges:
        if index != marker:
            continue
        if level:
            rise = cycle
        elif rise is not None:
            out.append((rise, cycle))
            rise = None
    return out


def marker_intervals(edges, marker=0):
    """Cycles from each rising edge of a marker to its next falling edge."""
    return [fall - rise for rise, fall in marker_pulses(edges, marker)]


def marker_rises(edges, marker=0):
    """The cycles of a marker's rising edges."""
    return [cycle for cycle, index, level in edges if index == marker and level]
