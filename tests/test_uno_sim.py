"""The uno_sim harness (tools/uno_sim/uno_sim.c, host/sim/avr/uno_sim.py) on
small AVR programs of its own (tools/uno_sim/test/*.c): exact cycle counts, pin
levels and timer registers, timed input edges counted by an ISR, UART0 both
ways at the baud rate, several instances at once, the stack paint, how a run
ends, and the named errors."""
import os
import subprocess
import time

import pytest

from conftest import REPO_ROOT, require_simavr, require_tool
from host.sim.avr import uno_sim
from host.sim.avr.uno_sim import (CYCLES_PER_MS, ElfError, SimavrUnavailable, UnoSim,
                                   UnoSimError, marker_intervals, marker_rises, parse_pin)
from shared.errors import AlexError

HARNESS = REPO_ROOT / "tools" / "uno_sim"
PROGRAMS = HARNESS / "build" / "test"
# 115200 baud with U2X at 16 MHz: UBRR 16, 8 bits a bit-time of 17 cycles,
# 10 bits (start, 8 data, stop) a byte.
CYCLES_PER_BYTE = 10 * 8 * 17


@pytest.fixture(scope="module")
def program():
    require_simavr()
    make = require_tool("make", "apt-get install make")
    require_tool("avr-gcc", "apt-get install gcc-avr avr-libc")
    uno_sim.build_library()
    built = subprocess.run([make, "-C", str(HARNESS), "test-programs"], capture_output=True,
                           text=True, timeout=120)
    assert built.returncode == 0, built.stdout + built.stderr
    return lambda name: PROGRAMS / (name + ".elf")


def test_cycles_of_a_known_loop_are_exact(program):
    with UnoSim(program("loop")) as sim:
        sim.add_marker("PB0")
        assert sim.run(100_000) == "done"
        # a busy loop stops on the cycle asked for (no instruction straddles it here)
        assert sim.cycle - 100_000 in (0, 1, 2)
        edges = sim.marker_edges()
    intervals = marker_intervals(edges)
    rises = marker_rises(edges)
    # see loop.c: sbi 2 + ldi 1 + 200 * 3 - 1 = 602; the whole period 756
    assert len(intervals) >= 100
    assert set(intervals) == {602}
    assert {b - a for a, b in zip(rises, rises[1:])} == {756}


def test_runs_lay_end_to_end_without_drift(program):
    with UnoSim(program("loop")) as sim:
        for _ in range(1000):
            sim.run(997)
        assert sim.target_cycle == 997_000
        assert 0 <= sim.cycle - 997_000 <= 3     # at most one instruction over


def test_pin_levels_and_pwm_registers(program):
    with UnoSim(program("pins")) as sim:
        sim.add_marker("D13")                 # PB5
        sim.run(20_000)
        timers = sim.timers()
        assert (timers["TCCR0A"], timers["TCCR0B"], timers["OCR0A"], timers["OCR0B"]) == (
            0xA3, 0x03, 0x40, 0xC8)
        assert (timers["TCCR1A"], timers["TCCR1B"], timers["ICR1"]) == (0x82, 0x19, 799)
        assert (timers["OCR1A"], timers["OCR1B"]) == (0x1234, 0x0321)
        assert (timers["TCCR2A"], timers["TCCR2B"], timers["OCR2A"], timers["OCR2B"]) == (
            0x21, 0x04, 0x11, 0x77)
        # the AVR's toggles of PB5, read back both as edges and as levels
        levels = []
        for _ in range(40):
            sim.run(1_000)
            levels.append(sim.pin("PB5"))
        edges = sim.marker_edges()
        assert len(set(levels)) == 2
        rises = marker_rises(edges)
        assert len(rises) >= 3 and len({b - a for a, b in zip(rises, rises[1:])}) == 1
        # an input the host drives, copied by the AVR to PB4
        assert sim.pin("PB4") == 0
        sim.drive("PD3", 1)
        sim.run(10_000)
        assert (sim.pin("PD3"), sim.pin("D12")) == (1, 1)
        assert (sim.port("B") & 0x30) == (0x10 | (sim.pin("PB5") << 5))
        sim.drive("PD3", 0)
        sim.run(10_000)
        assert sim.pin("PB4") == 0


def test_timed_edges_are_counted_by_an_isr_while_it_sleeps(program):
    with UnoSim(program("edges")) as sim:
        sim.run(2_000)
        start = sim.target_cycle
        sim.drive("D2", 0, start + 500)       # the pull-up held it high
        # 137 pulses spread over the next run, 10 cycles high: the main loop
        # writes PORTD after each wake-up, when the pin is low again
        for k in range(137):
            sim.drive("D2", 1, start + 1_000 + 150 * k)
            sim.drive("D2", 0, start + 1_010 + 150 * k)
        assert sim.pending_pin_changes == 1 + 2 * 137
        assert sim.run(30_000) == "done"
        assert sim.pending_pin_changes == 0
        assert sim.read_int(sim.symbol("rising_edges"), 2) == 137
        # it slept between edges and woke for each; its writes of PORTD did not
        # re-assert PD2's pull-up over the level the host drives (simavr would)
        assert sim.read_int(sim.symbol("wakeups"), 2) == 137
        # edges queued past the run's end wait for the next run
        sim.drive("D2", 1, sim.target_cycle + 40_000)
        sim.run(20_000)
        assert sim.read_int(sim.symbol("rising_edges"), 2) == 137
        sim.run(30_000)
        assert sim.read_int(sim.symbol("rising_edges"), 2) == 138


def test_a_sleeping_firmware_runs_faster_than_real_time(program):
    with UnoSim(program("edges")) as sim:
        began = time.monotonic()
        assert sim.run_ms(3_000) == "done"
        took = time.monotonic() - began
        assert sim.cycle >= 3_000 * CYCLES_PER_MS
    # simavr's own sleep callback would wait the 3 s out
    assert took < 1.0


def test_uart_both_ways_at_the_baud_rate(program):
    with UnoSim(program("echo")) as sim:
        sim.run_ms(1)
        banner = sim.uart_receive_stamped()
        assert bytes(b for _, b in banner) == b"UNO\n"
        # each byte waits for the one before to leave the wire: 10 bits of 8N1
        # (simavr alone would take 11: it counts a parity bit that is not there)
        gaps = [b[0] - a[0] for a, b in zip(banner, banner[1:])]
        assert all(CYCLES_PER_BYTE <= gap <= CYCLES_PER_BYTE + 12 for gap in gaps), gaps
        sent_at = sim.target_cycle
        sim.uart_send(b"q")
        sim.run_ms(1)
        (answered_at, answer), = sim.uart_receive_stamped()
        assert answer == ord("Q")
        assert CYCLES_PER_BYTE <= answered_at - sent_at <= CYCLES_PER_BYTE + 40
        data = bytes(range(256)) * 2 + b"end"
        assert sim.uart_send(data) == len(data)
        # 100 byte-times pass 100 bytes at most, not the whole queue
        sim.run(100 * CYCLES_PER_BYTE)
        early = sim.uart_receive()
        assert 90 <= len(early) <= 101
        assert sim.uart_pending > 0
        sim.run(len(data) * CYCLES_PER_BYTE)
        echoed = early + sim.uart_receive()
        assert echoed == bytes(b ^ 0x20 for b in data)
        assert sim.uart_pending == 0 and sim.uart_dropped == 0
        # a reset: bytes queued meanwhile wait for the receiver, unless dropped
        sim.reset()
        sim.uart_send(b"lost")
        assert sim.uart_discard() == 4 and sim.uart_pending == 0
        sim.uart_send(b"kept")
        sim.run_ms(1)
        assert sim.uart_receive() == b"UNO\n" + bytes(b ^ 0x20 for b in b"kept")


def test_several_instances_at_once(program):
    sims = [UnoSim(program("echo")) for _ in range(3)] + [UnoSim(program("loop"))]
    try:
        sims[3].add_marker("PB0")
        for i, sim in enumerate(sims[:3]):
            sim.uart_send(bytes([0x41 + i]) * (10 + i))
        for _ in range(30):
            for sim in sims:
                sim.run(CYCLES_PER_BYTE)
        for i, sim in enumerate(sims[:3]):
            assert sim.uart_receive() == b"UNO\n" + bytes([0x61 + i]) * (10 + i)
        assert set(marker_intervals(sims[3].marker_edges())) == {602}
        assert len({sim.cycle // 1000 for sim in sims}) == 1
    finally:
        for sim in sims:
            sim.close()


def test_stack_paint_sees_a_known_stack_use(program):
    with UnoSim(program("stack")) as sim:
        static_end = sim.symbol("_end")
        before = sim.stack()
        assert before["static_end"] == static_end
        assert before["stack_used_bytes"] == 0
        assert sim.run_ms(5) == "sleeping"
        stack = sim.stack()
    # deep() has a 400-byte local; with main's return address, its own and the
    # saved frame pointer it takes a little more, never less
    assert 400 <= stack["stack_used_bytes"] <= 420
    assert stack["stack_headroom_bytes"] == stack["stack_low"] - static_end
    assert stack["stack_headroom_bytes"] + stack["stack_used_bytes"] == 0x900 - static_end


def test_how_runs_end(program):
    with UnoSim(program("faults")) as sim:
        sim.write(sim.symbol("mode"), [0])
        assert sim.run_ms(10) == "sleeping"
        stopped = sim.cycle
        assert sim.run_ms(10) == "sleeping" and sim.cycle == stopped
        sim.reset()
        assert sim.harness_resets == 1 and sim.resets == 1
        assert sim.run_ms(1) == "sleeping"
    with UnoSim(program("faults")) as sim:
        sim.write(sim.symbol("mode"), [1])
        assert sim.run_ms(10) == "crashed"
        assert sim.run_ms(10) == "crashed"
    with UnoSim(program("faults")) as sim:
        sim.write(sim.symbol("mode"), [2])
        sim.write(sim.symbol("boots"), [0])
        assert sim.run_ms(100) == "done"
        # WDTO_15MS is 2048 periods of simavr's 128 kHz watchdog clock: 16 ms
        assert sim.resets == 6 and sim.harness_resets == 0
        assert sim.read(sim.symbol("boots"))[0] == 7


def test_named_errors(program, tmp_path):
    with pytest.raises(ElfError, match="no such file"):
        UnoSim(tmp_path / "missing.elf")
    text = tmp_path / "sketch.hex"
    text.write_text(":100000000C945C000C946E000C946E000C946E00CA\n")
    with pytest.raises(ElfError, match="not an ELF"):
        UnoSim(text)
    with pytest.raises(ElfError, match="another machine"):
        UnoSim("/bin/sh")
    with pytest.raises(ElfError, match="directory"):
        UnoSim(tmp_path)
    with UnoSim(program("loop")) as sim:
        with pytest.raises(UnoSimError, match="unknown pin"):
            sim.drive("PE1", 1)
        with pytest.raises(UnoSimError, match="no symbol"):
            sim.symbol("no_such_symbol")
        with pytest.raises(UnoSimError, match="RAMEND"):
            sim.read(0x8FF, 2)
        with pytest.raises(UnoSimError, match="SRAM"):
            sim.write(0x25, b"\x01")
    for error in (ElfError, SimavrUnavailable, UnoSimError):
        assert issubclass(error, AlexError)


def test_pin_names():
    assert parse_pin("PB5") == (0, 5) == parse_pin("d13")
    assert parse_pin("A0") == (1, 0) == parse_pin("PC0")
    assert parse_pin("D2") == (2, 2)
    for bad in ("D14", "A6", "PE0", "PB8", "", "13"):
        with pytest.raises(UnoSimError):
            parse_pin(bad)


def test_missing_simavr_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setattr(uno_sim, "LIBRARY", tmp_path / "build" / "libuno_sim.so")
    monkeypatch.setattr(uno_sim, "SIMAVR_HEADER", tmp_path / "no" / "sim_avr.h")
    with pytest.raises(SimavrUnavailable, match="apt-get install simavr libsimavr-dev"):
        uno_sim.build_library()


def test_a_failing_build_says_how_to_build(tmp_path, monkeypatch):
    require_simavr()
    require_tool("make", "apt-get install make")
    harness = tmp_path / "uno_sim"
    harness.mkdir()
    (harness / "uno_sim.c").write_text("this is not C\n")
    (harness / "Makefile").write_text((HARNESS / "Makefile").read_text())
    monkeypatch.setattr(uno_sim, "HARNESS_DIR", harness)
    monkeypatch.setattr(uno_sim, "LIBRARY", harness / "build" / "libuno_sim.so")
    with pytest.raises(SimavrUnavailable, match="make -C"):
        uno_sim.build_library()


def test_the_library_is_rebuilt_when_its_source_is_newer(program):
    library = uno_sim.LIBRARY
    old = library.stat().st_mtime
    source = HARNESS / "uno_sim.c"
    os.utime(library, (old, source.stat().st_mtime - 10))
    assert uno_sim._library_is_stale()
    uno_sim.build_library()
    assert not uno_sim._library_is_stale()


def test_the_run_step_does_not_change_what_the_avr_does(program):
    # the same sleeping, interrupt-driven firmware run in one go, in 1 ms steps,
    # in 997-cycle steps and in irregular ones down to a single cycle: the same
    # edges to the cycle (a run boundary splitting a sleep must not move a wake-up)
    irregular = [1, 2, 3, 17, 1000, 5000, 31, 1, 4999, 2]
    logs = []
    for steps in ([6_400_000], [16_000], [997], irregular):
        with UnoSim(program("ticker")) as sim:
            sim.add_marker("PC0")
            sim.add_marker("PC1")
            edges = []
            k = 0
            while sim.target_cycle < 6_400_000:
                sim.run(steps[k % len(steps)])
                k += 1
                edges.extend(sim.marker_edges())
            logs.append([e for e in edges if e[0] < 6_000_000])
    assert len(logs[0]) > 700
    assert logs[0] == logs[1] == logs[2] == logs[3]
