"""The firmware ELF in simavr as the twin's brain, in lockstep with the plant.

FirmwareBrain fills the brain slot (host/sim/brain_slot.py) with the binary
that would be flashed: an ATmega328P at 16 MHz in the tools/uno_sim harness
(host/sim/avr/uno_sim.py). The plant owns time. One twin step is 1 ms =
16,000 AVR cycles, cut where the firmware's own millisecond falls: its Timer2
interrupt starts a loop pass that reads the encoders (at cycle t_k of ms k),
runs robot.tick() and writes the motors. Step k:

  1. the encoder edges of the plant's last step (k-1 -> k), as quadrature
     on the encoder pins, spread evenly over [B(k-1), A(k)), then run the
     AVR to A(k) = t_k - EDGE_GUARD_CYCLES: every edge is counted before the
     firmware reads its counters, so it reads exactly the plant's counts;
  2. run to B(k) = t_k + TICK_WINDOW_CYCLES (RX_WINDOW_CYCLES in a step the
     host wrote bytes in): the pass of ms k (the control tick every 10 ms)
     has written the motors;
  3. decode each motor's signed PWM from the timer compare registers and
     the DRV8833 input pins as hal/motors.cpp drives them
     (host/sim/avr/firmware_motors.py);
  4. the UART bytes the firmware finished sending by B(k) go to the host;
     bytes the host writes go into the AVR's receiver at once (at B(k-1),
     where the AVR stands between steps), at the firmware's baud rate.

The twin then steps the plant 1 ms under those PWMs. A control tick that
has not written the motors by B(k) (longer than the window, or started late
behind a long command), or one due at ms k that did not run in ms k at all
(the loop still inside an earlier pass), breaks the lockstep: the plant ran
a step on the old PWM. That raises LateTickError, naming the twin time and
the cause; FirmwareBrain(elf, late="count") counts it in late_ticks instead
and goes on (a benchmark or a diagnostic run). The result is deterministic: the same ELF, script, course
and seed give the same trace. The firmware boots (reset to its first loop pass, about 136 ms
of AVR time) before the twin's time 0, with the plant at rest, as the Python
brain is ready at 0; so twin ms k is the firmware's clock_ms k and the two
brains' control ticks fall on the same milliseconds.

The trace's brain columns come from the firmware's memory: its Robot
object, located by host/sim/avr/firmware_layout.py.
"""
from array import array

from host.sim.avr.uno_sim import CYCLES_PER_MS, UnoSim, check_avr_elf
from host.sim.avr.firmware_layout import robot_fields
from host.sim.avr.firmware_motors import MotorBridges
from host.sim.avr.firmware_pins import FirmwareBrainError, read_pin_map

# Edges end this long before the pass of the next ms reads the counters
# (the interrupt's entry and the wake-up take well under 100 cycles).
EDGE_GUARD_CYCLES = 400
# The longest loop pass of a millisecond, to the motors' write, that the
# lockstep leaves room for. Measured on the real ELF (docs/benchmarks.md):
# control ticks of 524 cycles idle, up to ~5,000 in motion with PID and
# ~10,000 with fuzzy-PID. 1.2x that, under the 16,000 of the firmware's ms.
TICK_WINDOW_CYCLES = 12000
# A step in which host bytes arrive samples the motors later: the Python
# brain's UART model hands a step's bytes (up to 11) to the robot at the
# step's start, so a 10-byte STOP acts in the step it was written in; the
# firmware has it after 10 x 1,360 cycles on the wire and then decodes it.
# 14,500 leaves ~4,900 cycles for that decode, and the STOP lands in the same
# plant step as the Python brain's (docs/twin.md, "The co-simulation").
RX_WINDOW_CYCLES = 14500
MOTOR_WRITE_CYCLES = 400        # from the TICK marker's fall to motors_write() done
MIN_EDGE_SLOT_CYCLES = 200     # B, then A half a slot later: the ISR reads B settled
CONTROL_PERIOD_MS = 10          # the firmware's control ticks come every 10 ms from its boot
BOOT_LIMIT_MS = 3000            # the firmware must reach its loop within this
UART_BITS_PER_BYTE = 10         # 8N1
UCSR0A, UBRR0L = 0xC0, 0xC4
U2X0 = 1


def _um_to_mm(um):
    # drive_brain.h um_to_mm: rounded half away from zero
    return (um + 500) // 1000 if um >= 0 else -((-um + 500) // 1000)


LATE_MODES = ("raise", "count")
SIMAVR_CPU_SLEEPING = 3         # sim_avr.h: cpu_Limbo, cpu_Stopped, cpu_Running, cpu_Sleeping


class LateTickError(FirmwareBrainError):
    """A control tick of the firmware missed its step of the lockstep: the
    plant ran on the old PWM, so the run no longer says what the firmware
    would do on the robot. time_ms is the twin's ms of the tick, cause says why."""

    def __init__(self, time_ms, cause):
        super().__init__("late control tick at twin time %d ms: %s" % (time_ms, cause))
        self.time_ms = time_ms
        self.cause = cause

    def __reduce__(self):  # picklable (the cycles bench runs scripts in worker processes)
        return (LateTickError, (self.time_ms, self.cause))


class FirmwareBrain:
    name = "firmware"
    robot = None        # no Python robot behind this slot: the robot is in the ELF

    def __init__(self, elf, late="raise"):
        """late: "raise" (a late control tick is a LateTickError) or "count"
        (it is counted in late_ticks and the run goes on)."""
        if late not in LATE_MODES:
            raise ValueError("late must be one of %r, got %r" % (LATE_MODES, late))
        self.late = late
        elf = check_avr_elf(elf)
        self.pins = read_pin_map()
        self.robot_address, self.layout = robot_fields(elf)
        self.sim = UnoSim(elf)
        self.elf = self.sim.elf
        pins = self.pins
        self.tick_marker = self.sim.add_marker(pins["MARKER_TICK"])
        self.control_marker = self.sim.add_marker(pins["MARKER_CONTROL"])
        self.bridges = MotorBridges(pins)
        # encoder pins: [A pin, B pin, A level, B level] per wheel. The edges
        # follow the plant's counts as they reach these pins (its [wiring]);
        # pins.h's *_ENCODER_REVERSED flags are the firmware's to apply.
        self._encoders = [[pins["%s_A" % w], pins["%s_B" % w], 1, 1] for w in ("LEFT", "RIGHT")]
        self._encoders_idle_high()
        self.left_pwm = 0
        self.right_pwm = 0
        self.control_ticked = False
        self.late_ticks = 0
        self.late_causes = []           # (twin ms, cause) of each late tick, in count mode
        self.failure = None             # the LateTickError raised, raised again by step()
        self._window = None             # (twin ms, t_k, B(k)) of the step being run
        self._rise_window = None        # that of the window the TICK pulse rose in
        self._control_due_ms = None     # the twin ms of the next control tick
        self._control_ran_ms = None     # the twin ms of the last one
        self._write_ms = None           # the twin ms the host last wrote bytes in
        self.control_tick_cycles = array("I")   # TICK pulses that ran the brain, in cycles
        self.boots = 0
        self._tx_out = bytearray()
        self._tx_wait = []              # (cycle the byte is off the wire, byte)
        self._rx_waiting = b""          # what the harness's 128 KiB queue did not take
        self._plant_ticks = None        # the counts the encoder pins have shown
        self._control_level = 0
        self._tick_high_since = None
        self._first_step = False
        self._control_now = False
        self._rx_step = False
        self._boot()

    # -- the slot's interface ------------------------------------------------
    def write(self, data):
        self._rx_step = True
        self._write_ms = None if self._window is None else self._window[0] + 1
        self._rx_waiting += bytes(data)
        self._feed_rx()

    def _feed_rx(self):
        taken = self.sim.uart_send(self._rx_waiting)
        self._rx_waiting = self._rx_waiting[taken:]

    def read(self):
        data = bytes(self._tx_out)
        self._tx_out.clear()
        return data

    def power_on(self, now_ms):
        """The RESET pin: the firmware boots again (its ~136 ms run in twin
        time, motors off meanwhile) and its encoder counters restart at 0."""
        self._encoders_idle_high()
        self.sim.reset()
        self._tx_wait.clear()
        self._rx_waiting = b""
        self._t0 = None
        self._first_step = False
        self._tick_high_since = None
        self._window = self._rise_window = self._control_due_ms = None
        self.boots += 1

    def step(self, now_ms, left_ticks, right_ticks):
        if self.failure is not None:                 # the lockstep is broken: no more steps
            raise self.failure
        sim = self.sim
        if self._rx_waiting:                         # the harness's queue was full
            self._feed_rx()
        if self._first_step:                         # ms 0's pass ran as the boot's last
            self._first_step = False
            self._plant_ticks = (left_ticks, right_ticks)
        elif self._t0 is None:                       # booting: 1 ms at a time until its loop runs
            self._control_now = False
            # no edges while it boots: its counters start at 0 when its loop
            # starts, and an INT pin low at reset stalls simavr (_encoders_idle_high)
            self._plant_ticks = (left_ticks, right_ticks)
            start = sim.target_cycle
            self._run_to(start + CYCLES_PER_MS)
            if self._t0 is not None and self._next_b <= sim.target_cycle:
                self._next_b += CYCLES_PER_MS
        else:
            self._control_now = False
            a = self._next_b - TICK_WINDOW_CYCLES - EDGE_GUARD_CYCLES
            self._inject(left_ticks, right_ticks, sim.target_cycle, a)
            extra = RX_WINDOW_CYCLES - TICK_WINDOW_CYCLES if self._rx_step else 0
            self._rx_step = False
            self._window = (now_ms, self._next_b - TICK_WINDOW_CYCLES, self._next_b + extra)
            self._run_to(max(a, sim.target_cycle))
            self._run_to(self._next_b + extra)
            self._next_b += CYCLES_PER_MS
            self._check_due(now_ms)
        self.control_ticked = self._control_now
        self.left_pwm, self.right_pwm = self.bridges.decode(self.sim)
        self._move_tx(sim.target_cycle)

    def trace_row(self):
        f = self._field
        return (f("state"), f("last_left"), f("last_right"), f("left_pwm"), f("right_pwm"),
                _um_to_mm(f("x_um")), _um_to_mm(f("y_um")), f("heading_mdeg"))

    # -- more than the slot asks ----------------------------------------------
    def field(self, name):
        """One of firmware_layout.FIELDS, read from the firmware's Robot now."""
        return self._field(name)

    def close(self):
        self.sim.close()

    @property
    def resets(self):
        return self.sim.resets

    def stack(self):
        return self.sim.stack()

    # -- inside ---------------------------------------------------------------
    def _boot(self):
        """Runs the AVR from reset to its first loop pass's end: twin ms 0."""
        self._t0 = None
        self._plant_ticks = None
        limit = self.sim.target_cycle + BOOT_LIMIT_MS * CYCLES_PER_MS
        while self._t0 is None or self._tick_high_since is not None:
            if self.sim.target_cycle >= limit:
                raise FirmwareBrainError(
                    "%s never ran its loop (no TICK marker pulse on %s in %d ms of AVR time): "
                    "is it ALEX's sketch? `make -C firmware_arduino`"
                    % (self.elf, self.pins["MARKER_TICK"], BOOT_LIMIT_MS))
            self._run_to(self.sim.target_cycle + CYCLES_PER_MS // 16)
        # Twin ms 0 is this pass's window: the first step only reports it.
        self._run_to(self._next_b)
        self._next_b += CYCLES_PER_MS
        self._first_step = True

    def _run_to(self, cycle):
        state = self.sim.run_until(cycle)
        if state != "done":
            raise FirmwareBrainError("the firmware stopped in simavr (%s) at PC 0x%04x, cycle "
                                     "%d: %s" % (state, self.sim.pc, self.sim.cycle,
                                                 self.sim.log.strip()[-200:] or "no log"))
        tick, control = self.tick_marker, self.control_marker
        for cycle_at, marker, level in self.sim.marker_edges():
            if marker == control:
                self._control_level = level
            elif marker == tick:
                if level:
                    self._tick_high_since = cycle_at
                    self._rise_window = self._window
                    if self._t0 is None:            # the first pass after a reset: sync
                        self._t0 = cycle_at
                        self._next_b = cycle_at + TICK_WINDOW_CYCLES
                elif self._tick_high_since is not None:
                    if self._control_level:
                        self._control_now = True
                        self.control_tick_cycles.append(cycle_at - self._tick_high_since)
                        self._check_control_tick(self._tick_high_since, cycle_at)
                    self._tick_high_since = None

    def _check_control_tick(self, rose, fell):
        """A control tick ran from cycle `rose` to `fell`: its motors must be
        written by the end of the window it started in."""
        window = self._rise_window
        if window is None:                           # booting: no step reads the motors yet
            return
        ms, start, end = window
        self._control_ran_ms = ms
        due = self._control_due_ms
        self._control_due_ms = ms + CONTROL_PERIOD_MS
        written = fell + MOTOR_WRITE_CYCLES
        if written > end:
            began, took = rose - start, fell - rose
            if began > took:
                why = ("the loop pass reached robot.tick() %d cycles into its ms, behind a "
                       "long command or received bytes earlier in the pass" % began)
            else:
                why = ("the control tick ran %d cycles, from cycle %d of its ms" % (took, began))
            self._late(ms, "%s; its motors were written at cycle %d, after the lockstep "
                           "read them at cycle %d (the window)" % (why, written - start,
                                                                   end - start))
        elif due is not None and ms != due:
            self._late(due, "the control tick due at ms %d ran at ms %d (the loop was inside "
                            "an earlier pass)" % (due, ms))

    def _check_due(self, now_ms):
        """After step now_ms's window: its due control tick must have run in it."""
        due = self._control_due_ms
        if due is None or now_ms != due or self._control_ran_ms == now_ms:
            return
        if self._tick_high_since is not None and self._rise_window is not None \
                and self._rise_window[0] == now_ms:
            return          # a pass of this ms is in robot.tick(): judged when it ends
        self._control_due_ms = None                  # reported once; the next tick re-arms it
        host = "" if self._write_ms is None else \
            "; the host's last bytes went in at ms %d" % self._write_ms
        if self._asleep():
            why = ("the loop was asleep: it slept through the ms's clock interrupt, which had "
                   "come before it went to sleep (the loop's sleep race)")
        else:
            why = ("the loop was behind, inside a longer pass (a command, or the EEPROM, "
                   "taking over a millisecond in robot.receive())")
        self._late(now_ms, "no control tick ran by the end of its ms's window: %s%s"
                           % (why, host))

    def _asleep(self):
        """Whether the AVR sleeps now (simavr's cpu_Sleeping)."""
        try:
            return self.sim._lib.uno_sim_state(self.sim._handle()) == SIMAVR_CPU_SLEEPING
        except AttributeError:          # a harness without the call: say nothing of it
            return False

    def _late(self, time_ms, cause):
        self.late_ticks += 1
        if self.late == "count":
            self.late_causes.append((time_ms, cause))
            return
        self.failure = LateTickError(time_ms, cause)
        raise self.failure

    def _encoders_idle_high(self):
        """Both channels high (an idle open-collector encoder on its pull-up)
        while the AVR resets: simavr 1.6 starts polling an INT0/INT1 pin that
        is low at reset as a low-level interrupt (EICRA is 0 then) and keeps
        polling it after the firmware selects any-edge, which ran the
        co-simulation ~200x slower (0.26 s of CPU per 0.3 s simulated)."""
        for encoder in self._encoders:
            encoder[2] = encoder[3] = 1
            self.sim.drive(encoder[0], 1)
            self.sim.drive(encoder[1], 1)

    def _inject(self, left_ticks, right_ticks, start, end):
        """Quadrature edges for the counts' change, spread over [start, end):
        per tick, B first (if it must change) then A half a slot later, so
        the A edge's interrupt reads a settled B (hal/encoders.cpp)."""
        if self._plant_ticks is None:
            self._plant_ticks = (left_ticks, right_ticks)
            return
        deltas = (left_ticks - self._plant_ticks[0], right_ticks - self._plant_ticks[1])
        self._plant_ticks = (left_ticks, right_ticks)
        events = []
        for encoder, delta in zip(self._encoders, deltas):
            count = abs(delta)
            if not count:
                continue
            slot = max(MIN_EDGE_SLOT_CYCLES, (end - start) // count)
            forward = delta > 0
            for i in range(count):
                at = start + i * slot
                # +1 when A differs from B after A's edge: so B must equal A before it
                if (encoder[2] == encoder[3]) != forward:
                    encoder[3] ^= 1
                    events.append((at + slot // 4, encoder[1], encoder[3]))
                encoder[2] ^= 1
                events.append((at + (3 * slot) // 4, encoder[0], encoder[2]))
        events.sort()
        for at, pin, level in events:
            self.sim.drive(pin, level, at_cycle=at)

    def _move_tx(self, now_cycle):
        sim = self.sim
        sent = sim.uart_receive_stamped()
        if sent:
            byte_cycles = self._byte_cycles()
            self._tx_wait.extend((cycle + byte_cycles, byte) for cycle, byte in sent)
        if self._tx_wait:
            done = 0
            for off_wire, byte in self._tx_wait:
                if off_wire > now_cycle:
                    break
                self._tx_out.append(byte)
                done += 1
            del self._tx_wait[:done]

    def _byte_cycles(self):
        sim = self.sim
        ubrr = sim.read_int(UBRR0L, 2) & 0x0FFF
        per_bit = 8 if (sim.read_int(UCSR0A, 1) >> U2X0) & 1 else 16
        return UART_BITS_PER_BYTE * per_bit * (ubrr + 1)

    def _field(self, name):
        offset, size, signed = self.layout[name]
        return self.sim.read_int(self.robot_address + offset, size, signed=signed)
