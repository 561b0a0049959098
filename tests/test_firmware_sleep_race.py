"""The loop's sleep race (issue 17 §2) in simavr: a timer interrupt inside a
pass, and the next pass on time.

tools/uno_sim/test/sleep_race.cpp runs the sketch's loop shape over the real
hal/sleep.h and hal/clock.cpp (PASS high, read the ms, work, PASS low, sleep
unless the ms changed since the read). Pairs of passes put the next 1 ms
interrupt inside a long pass at every offset from its ms read (the pass starts
at a stepped phase of the ms, woken by a one-shot Timer1 compare) and from its
end (its length steps, in 1-cycle steps across the end, the sleep check and
the sleep): one sweep, ~1,620 interrupts inside a pass and ~100 in the cycles
after it. Two negative controls show the test can fail: sleep_race_racy.elf,
the old loop (sleep_mode() after the pass, no check), sleeps through every
interrupt that came after the ms read; sleep_race_unguarded.elf (the check
with interrupts on, then sleep_mode()) sleeps through those that come in the
few cycles between the check and the sleep instruction, the window
hal/sleep.h's cli() closes.

The harness sees each interrupt on OC2A (PB3), which Timer2 toggles at the
compare match that raises the clock's interrupt, and each pass's ms (its low
two bits on PC2, PC3). For each interrupt the lateness is the cycles from the
interrupt, or from the end of the pass it came in if that is later (a pass is
not preempted), to the start of the next pass. All is in simavr's cycles:
nothing depends on the machine's speed. test_report prints the figures."""
import bisect
import subprocess

import pytest

from conftest import REPO_ROOT, require_simavr, require_tool
from host.sim.avr import uno_sim
from host.sim.avr.uno_sim import CYCLES_PER_MS, UnoSim

HARNESS = REPO_ROOT / "tools" / "uno_sim"
PROGRAMS = HARNESS / "build" / "test"
VARIANTS = {"fixed": "sleep_race", "racy": "sleep_race_racy",
            "unguarded": "sleep_race_unguarded"}
PASS, SWEPT, MS0, MS1, OC2A = "PC0", "PC1", "PC2", "PC3", "PB3"
CHUNK_MS = 200                  # edges are read between chunks (65,536 fit)
MAX_MS = 20_000                 # a sweep takes ~2,400 ms (fixed) to ~3,400 (racy)
# An interrupt within this many cycles after PASS fell came before the loop
# was asleep, or at its sleep: the sleep check (fixed, unguarded) or
# sleep_mode() (racy) is 5-35 cycles after PASS falls.
AT_END_CYCLES = 64
# "Within a few hundred cycles": the fixed loop's worst is ~100 (an interrupt
# at its sleep check: the ISR, then the next pass); its wake from sleep ~64.
ON_TIME_CYCLES = 300
# Slept through: the next pass waits for the next interrupt, most of a ms.
SLEPT_THROUGH_CYCLES = 1_000


@pytest.fixture(scope="module")
def program():
    require_simavr()
    make = require_tool("make", "apt-get install make")
    require_tool("avr-gcc", "apt-get install gcc-avr avr-libc")
    require_tool("avr-g++", "apt-get install gcc-avr avr-libc")
    uno_sim.build_library()
    built = subprocess.run([make, "-C", str(HARNESS), "test-programs"], capture_output=True,
                           text=True, timeout=300)
    assert built.returncode == 0, built.stdout + built.stderr
    return lambda name: PROGRAMS / (name + ".elf")


def run_sweep(elf):
    """Runs until the long passes have swept all their ends once (SWEPT high);
    returns (interrupt cycles, passes as (rise, fall, ms & 3))."""
    edges = []
    with UnoSim(elf) as sim:
        markers = {pin: sim.add_marker(pin) for pin in (PASS, SWEPT, MS0, MS1, OC2A)}
        while not sim.pin(SWEPT):
            assert sim.target_cycle < MAX_MS * CYCLES_PER_MS, "the sweep did not end"
            assert sim.run_ms(CHUNK_MS) == "done", sim.log
            edges.extend(sim.marker_edges())
        assert sim.resets == 0
    interrupts = [cycle for cycle, marker, _ in edges if marker == markers[OC2A]]
    passes = []
    ms_bits = [0, 0]
    rise = None
    for cycle, marker, level in edges:
        if marker == markers[MS0]:
            ms_bits[0] = level
        elif marker == markers[MS1]:
            ms_bits[1] = level
        elif marker == markers[PASS]:
            if level:
                rise = cycle
            elif rise is not None:
                passes.append((rise, cycle, ms_bits[0] | ms_bits[1] << 1))
                rise = None
    return interrupts, passes


def analyse(interrupts, passes):
    """Each interrupt k (it makes the ms k + 1) against the last pass that
    started before it: 'in pass' (after that pass read the ms, before PASS
    fell), 'before read' (in the pass, before its read: it saw the new ms),
    'at end' (within AT_END_CYCLES after PASS fell) or 'asleep'."""
    rises = [p[0] for p in passes]
    events = []
    for k, t in enumerate(interrupts[:-1]):       # the last ms has no end yet
        i = bisect.bisect_right(rises, t)           # passes[i]: the first to start after t
        if i == 0 or i == len(passes):
            continue
        rise, fall, ms = passes[i - 1]
        if t < fall:
            assert ms in (k % 4, (k + 1) % 4), "OC2A is not the clock's interrupt"
            kind = "in pass" if ms == k % 4 else "before read"
        elif t - fall < AT_END_CYCLES:
            kind = "at end"
        else:
            kind = "asleep"
        following = passes[i]
        events.append({
            "k": k, "kind": kind, "late": following[0] - max(t, fall),
            "from_start": t - rise, "to_end": fall - t,
            # the next pass read this interrupt's ms (it did not sleep through it)
            "next_read_its_ms": following[2] == (k + 1) % 4,
            # this ms (up to the next interrupt) has a pass starting in it
            "ms_has_a_pass": following[0] < interrupts[k + 1],
        })
    return events


def of_kind(events, *kinds):
    return [e for e in events if e["kind"] in kinds]


def figures(events, kind):
    chosen = of_kind(events, kind)
    late = [e["late"] for e in chosen]
    return {"n": len(chosen), "late_min": min(late, default=None),
            "late_max": max(late, default=None),
            "ms_skipped": sum(1 for e in chosen if not e["ms_has_a_pass"])}


@pytest.fixture(scope="module")
def runs(program):
    return {variant: run_sweep(program(elf)) for variant, elf in VARIANTS.items()}


@pytest.fixture(scope="module")
def events(runs):
    return {variant: analyse(*run) for variant, run in runs.items()}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_the_interrupt_observer_is_the_clock(runs, variant):
    interrupts, passes = runs[variant]
    # Timer2 in CTC (clk/64, OCR2A 249): a compare match every 16,000 cycles,
    # stamped by simavr at the end of the instruction under way (<= 4 cycles)
    assert len(interrupts) > 2000
    base = min(t - 16_000 * k for k, t in enumerate(interrupts))
    assert {t - 16_000 * k - base for k, t in enumerate(interrupts)} <= set(range(5))
    # each pass read the ms the interrupts before it make (before its end, if
    # one came between its start and its read)
    for rise, fall, ms in passes:
        assert ms in (bisect.bisect_left(interrupts, rise) % 4,
                      bisect.bisect_left(interrupts, fall) % 4)


def check_every_offset(inside, at_end):
    """Straddling passes at every offset: the interrupt from just after the
    ms read to the pass's last cycles, in every 1,000-cycle bucket from either
    end, in 1-cycle steps near the end (an interrupt inside a pass lengthens it
    by the ISR, 58 cycles, the least to_end), then after PASS fell."""
    assert len(inside) >= 1000 and len(at_end) >= 50, (len(inside), len(at_end))
    assert {e["from_start"] // 1000 for e in inside} >= set(range(15))
    assert {e["to_end"] // 1000 for e in inside} >= set(range(14))
    assert min(e["to_end"] for e in inside) < 100
    assert len({e["to_end"] for e in inside if e["to_end"] < 300}) >= 100
    assert len({e["to_end"] for e in at_end}) >= 30


def test_fixed_loop_starts_the_next_pass_on_time(events):
    fixed = events["fixed"]
    inside, at_end = of_kind(fixed, "in pass"), of_kind(fixed, "at end")
    check_every_offset(inside, at_end)
    # none slept through: the next pass starts within a few hundred cycles of
    # the pass's end, reads the interrupt's ms, and every ms has a pass
    worst = max(inside + at_end, key=lambda e: e["late"])
    assert worst["late"] <= ON_TIME_CYCLES, worst
    assert all(e["next_read_its_ms"] for e in inside + at_end)
    assert all(e["ms_has_a_pass"] for e in fixed)
    # and an interrupt while asleep wakes the next pass as quickly
    assert max(e["late"] for e in of_kind(fixed, "asleep")) <= ON_TIME_CYCLES


def test_racy_control_sleeps_through_every_interrupt_in_a_pass(events):
    racy = events["racy"]
    inside, at_end = of_kind(racy, "in pass"), of_kind(racy, "at end")
    check_every_offset(inside, at_end)
    # the CPU wakes at the next interrupt: the next pass is late by the rest
    # of the ms, reads the ms after, and the interrupt's ms has no pass at all
    assert min(e["late"] for e in inside) > SLEPT_THROUGH_CYCLES
    assert not any(e["next_read_its_ms"] or e["ms_has_a_pass"] for e in inside)
    # after PASS fell, those before the sleep instruction are slept through too
    slept = [e for e in at_end if e["late"] > SLEPT_THROUGH_CYCLES]
    assert slept and all(not e["ms_has_a_pass"] for e in slept)
    assert sum(1 for e in racy if not e["ms_has_a_pass"]) == len(inside) + len(slept)


def test_unguarded_control_sleeps_through_the_check_window(events):
    unguarded = events["unguarded"]
    inside, at_end = of_kind(unguarded, "in pass"), of_kind(unguarded, "at end")
    check_every_offset(inside, at_end)
    # the check sees every interrupt that came in the pass...
    assert max(e["late"] for e in inside) <= ON_TIME_CYCLES
    # ...but not one between the check and the sleep instruction, a few cycles
    # after PASS fell: those ms have no pass
    slept = [e for e in at_end if e["late"] > SLEPT_THROUGH_CYCLES]
    assert slept and all(not e["ms_has_a_pass"] for e in slept)
    assert max(-e["to_end"] for e in slept) < AT_END_CYCLES
    assert sum(1 for e in unguarded if not e["ms_has_a_pass"]) == len(slept)


def test_report(events, capsys):
    """The figures of each build, printed: interrupts in a pass (after its ms
    read), at its end (after PASS fell, before or at the sleep), while asleep;
    the lateness range in cycles and the ms that had no pass."""
    lines = []
    for variant in ("fixed", "racy", "unguarded"):
        parts = []
        for kind in ("in pass", "at end", "asleep"):
            f = figures(events[variant], kind)
            parts.append("%s %d (late %s-%s cycles, %d ms skipped)"
                         % (kind, f["n"], f["late_min"], f["late_max"], f["ms_skipped"]))
        lines.append("%s %s: %s" % (VARIANTS[variant], variant, "; ".join(parts)))
    with capsys.disabled():
        print("".join("\nsleep race: " + line for line in lines))
    assert len(lines) == 3
