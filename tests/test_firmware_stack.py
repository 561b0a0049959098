"""The static worst-case stack depth (host/firmware/stack_depth.py) against
what the stack really takes, and what it refuses:
  * on tools/uno_sim/test/stack.c (a 400-byte local, every byte written) the
    static figure equals the painted high-water mark in simavr, to the byte;
  * on the sketch, driven in simavr through every command (the fuzzy layer
    on, SET_PARAMS, SAVE, each motion), the static worst case is at least
    the measured maximum;
  * a call through a function pointer (icall), recursion, and an interrupt
    handler that sets I again (nesting) are each refused with a named error,
    and `alex firmware size` then shows why instead of a figure.
"""
import subprocess
import sys

import pytest

from conftest import REPO_ROOT, require_simavr, require_tool, run_alex
from host.firmware import build, stack_depth
from host.firmware.stack_depth import StackDepthError
from shared.drive import config

import test_firmware_hal_sim as hal_sim
from test_cosim import build_sketch

HARNESS = REPO_ROOT / "tools" / "uno_sim"


def avr_program(tmp_path, name, source):
    """A small C program for the ATmega328P at -Os, as tools/uno_sim's are built."""
    gcc = require_tool("avr-gcc", "apt-get install gcc-avr avr-libc")
    require_tool("avr-objdump", "apt-get install binutils-avr")
    c_file = tmp_path / (name + ".c")
    c_file.write_text(source)
    elf = tmp_path / (name + ".elf")
    built = subprocess.run([gcc, "-mmcu=atmega328p", "-Os", "-o", str(elf), str(c_file)],
                           capture_output=True, text=True, timeout=120)
    assert built.returncode == 0, built.stderr
    return elf


def test_static_depth_equals_the_painted_stack_of_a_known_program(capsys):
    require_simavr()
    make = require_tool("make", "apt-get install make")
    require_tool("avr-gcc", "apt-get install gcc-avr avr-libc")
    require_tool("avr-objdump", "apt-get install binutils-avr")
    from host.sim.avr import uno_sim
    uno_sim.build_library()
    built = subprocess.run([make, "-C", str(HARNESS), "test-programs"], capture_output=True,
                           text=True, timeout=120)
    assert built.returncode == 0, built.stdout + built.stderr
    elf = HARNESS / "build" / "test" / "stack.elf"
    report = stack_depth.stack_report(elf)
    with uno_sim.UnoSim(elf) as sim:
        assert sim.run_ms(5) == "sleeping"
        measured_bytes = sim.stack()["stack_used_bytes"]
    with capsys.disabled():
        print("\nstack.c: static %d B, painted %d B" % (report["worst_bytes"], measured_bytes))
    # main's call of deep() (2 B), deep's saved Y (2 B) and its 400-byte local,
    # main's own call from the start-up (2 B): the local is written whole, so
    # the paint sees every byte the analysis counts
    assert report["interrupt_bytes"] == 0 and report["interrupt_path"] == []
    assert report["worst_bytes"] >= 400
    assert report["worst_bytes"] == measured_bytes


SESSION_MS = 300


def test_static_worst_case_covers_the_measured_stack_of_the_sketch(capsys):
    """Every command through simavr, each given 300 ms: the painted
    high-water mark over the whole session is at most the static figure."""
    elf = build_sketch()
    require_tool("avr-objdump", "apt-get install binutils-avr")
    from host.sim.avr.uno_sim import UnoSim
    sizes = build.elf_sizes(elf)
    report = stack_depth.stack_report(elf, sizes["ram"])
    with UnoSim(elf) as sim:
        link = hal_sim.session(sim)
        link.send("GET_GAINS")
        link.pump(20)
        gains = list(link.replies("GAINS")[-1][1])
        names = [field[0] for field in hal_sim.m.BY_NAME["GAINS"].fields]
        gains[names.index("fuzzy")] = 1              # the fuzzy layer's retune path too
        params = tuple(config.DEFAULT_PARAMS.to_wire())
        commands = [("SET_PARAMS",) + params, ("SET_GAINS",) + tuple(gains), ("GET_PARAMS",),
                    ("GET_STATUS",), ("MOVE", 200, 150), ("STOP",), ("TURN", 90, 90),
                    ("STOP",), ("GOTO_SETPOINT", 5, 200), ("STOP",),
                    ("DRIVE_OPEN_LOOP", 100, -100, 200), ("HEARTBEAT", 1, 500), ("CLEAR",),
                    ("SAVE",), ("PING",), ("GET_GAINS",)]
        for name, *values in commands:
            answered = len(link.frames)
            link.send(name, *values)
            link.pump(SESSION_MS)
            replies = [f[3] for f in link.frames[answered:]
                       if f[1] == hal_sim.m.REPLY and f[2] == link.seq]
            assert replies and replies[0] != hal_sim.m.BY_NAME["NACK"].msg_id, (name, replies)
        assert sim.resets == 0
        measured = sim.stack()
    with capsys.disabled():
        print("\nsketch stack: static worst %d B, measured %d B (%d B above static RAM left "
              "at the deepest), static headroom %d B"
              % (report["worst_bytes"], measured["stack_used_bytes"],
                 measured["stack_headroom_bytes"], report["headroom_bytes"]))
    assert measured["stack_used_bytes"] > 0
    assert report["worst_bytes"] >= measured["stack_used_bytes"], (report, measured)
    assert report["headroom_bytes"] <= measured["stack_headroom_bytes"]


ICALL = """
#include <avr/io.h>
void (* volatile hook)(void);
static void toggle(void) { PORTB ^= 1; }
int main(void) { hook = toggle; hook(); for (;;) ; }
"""

RECURSION = """
#include <avr/io.h>
volatile unsigned char n;
__attribute__((noinline)) unsigned fib(unsigned char k) {
    return k < 2 ? k : fib(k - 1) + fib(k - 2);
}
int main(void) { PORTB = fib(n); for (;;) ; }
"""

NESTING = """
#include <avr/interrupt.h>
#include <avr/io.h>
ISR(INT0_vect, ISR_NOBLOCK) { PORTB ^= 1; }
int main(void) { EIMSK = 1; sei(); for (;;) ; }
"""


@pytest.mark.parametrize("name, source, words", [
    ("icall", ICALL, ["indirect icall in main"]),
    ("recursion", RECURSION, ["recursion: fib -> fib"]),
    ("nesting", NESTING, ["sets I (sei) under interrupt handler __vector_1", "nested"]),
])
def test_what_cannot_be_bounded_is_refused(tmp_path, name, source, words):
    elf = avr_program(tmp_path, name, source)
    with pytest.raises(StackDepthError) as raised:
        stack_depth.stack_report(elf)
    for word in words:
        assert word in str(raised.value), str(raised.value)
    # `alex firmware size` still gives flash and RAM, and says why the stack has no figure
    result = run_alex(["firmware", "size", "--elf", str(elf)])
    assert result.returncode == 0, result.stderr
    stack_line = result.stdout.splitlines()[3]
    assert stack_line.startswith("stack: not bounded: ") and words[0] in stack_line, stack_line


def test_the_module_runs_on_its_own(tmp_path):
    elf = avr_program(tmp_path, "plain", "int main(void) { for (;;) ; }\n")
    result = subprocess.run([sys.executable, "-m", "host.firmware.stack_depth",
                             str(elf)], capture_output=True, text=True, timeout=60,
                            cwd=str(REPO_ROOT))
    assert result.returncode == 0, result.stderr
    report = stack_depth.stack_report(elf, build.elf_sizes(elf)["ram"])
    assert result.stdout.splitlines()[0] == stack_depth.stack_line(report)
    # the start-up's call of main: its return address, nothing else
    assert report["worst_bytes"] == 2
