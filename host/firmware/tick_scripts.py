"""Seeded random command scripts for the shipped sketch in simavr: the
control tick's figure of `alex firmware cycles`.

A script is what a host might send over a few seconds: HELLO, then a random
mix of MOVE, TURN, GOTO_SETPOINT, DRIVE_OPEN_LOOP, STOP, CLEAR, SET_GAINS
(random gains, the fuzzy layer toggled, often mid-motion), SET_PARAMS,
HEARTBEAT, GET_STATUS and SET_TELEMETRY at a random rate (1-500 Hz or off)
and a random millisecond (its phase against the control ticks), and the
host's HEARTBEAT every HEARTBEAT_PERIOD_MS at a random phase. Each script
is drawn from its seed alone (random.Random(seed)), so the worst one is
replayed by its seed: `alex firmware cycles --seed N`.

The sketch runs in the co-simulation's lockstep (host/sim/avr/firmware_brain.py)
against a small plant: each wheel's count moves by its PWM (beyond a
deadband) times a per-script gain that differs per side, so motions track,
settle, time out, hand over from a GOTO's turn to its straight leg, and
sometimes disconnect (then CLEAR has something to clear).

What is timed (firmware_arduino/alex/src/hal/markers.h): TICK (PC0) is high
from the start of each loop pass, right after the wake-up, to the end of its
motors_write(); CONTROL (PC1) rises in the passes that ran the brain. A
control tick's cycles are counted from the cycle at which its pass would
start on time (the clock interrupt's wake-up, as in the passes that start
from sleep: the mode of the passes' phase in the millisecond) to TICK's fall:
so a pass that starts late, behind a long command or an earlier pass, counts
its delay too. Telemetry's framing and UART queuing run after TICK falls
(alex.ino), outside the control tick.
"""
import random
import struct
from collections import Counter

from host.sim.avr.uno_sim import CYCLES_PER_MS

SCRIPT_MS = 4000
TELEMETRY_RATES_HZ = (1, 2, 5, 10, 20, 25, 30, 33, 50, 60, 77, 100, 125, 150, 200, 250, 333,
                      400, 499, 500)
SETTLE_MS = 300          # the script's last commands are this long before its end


def _gains(rng, fuzzy):
    """SET_GAINS values near the defaults, now and then far from them."""
    from shared.drive import config
    base = list(config.DEFAULT_GAINS.to_wire())
    out = []
    for i, value in enumerate(base):
        if i == 6:
            out.append(1 if fuzzy else 0)
            continue
        low, high = (8, 524272) if i in (7, 8) else (0, 32767 if i in (1, 4, 10) else 8388352)
        if rng.random() < 0.1:
            v = rng.randint(low, high)
        else:
            v = int(value * rng.uniform(0.3, 3.0))
        out.append(max(low, min(high, v)))
    return out


def _params(rng):
    return [rng.randint(30000, 120000), rng.randint(80000, 300000), rng.randint(20, 2000),
            rng.randint(20, 3000), rng.randint(0, 80)]


def random_script(seed, script_ms=SCRIPT_MS):
    """(at_ms, name, values) of one seeded script, in time order, and its plant
    (per-wheel gains in ticks per second per PWM step, and the deadband)."""
    rng = random.Random(seed)
    plan = [(rng.randint(2, 20), "HELLO", [rng.randint(1, 65535)])]
    t = plan[0][0] + rng.randint(1, 40)
    telemetry_at = rng.randint(t, t + 600)
    rate = 0 if rng.random() < 0.05 else rng.choice(TELEMETRY_RATES_HZ + (rng.randint(1, 500),))
    plan.append((telemetry_at, "SET_TELEMETRY", [rate]))
    if rng.random() < 0.3:           # a second rate and phase later on
        plan.append((rng.randint(telemetry_at + 1, script_ms - SETTLE_MS), "SET_TELEMETRY",
                     [rng.choice(TELEMETRY_RATES_HZ)]))
    fuzzy = rng.random() < 0.8
    plan.append((t, "SET_GAINS", _gains(rng, fuzzy)))
    kinds = (("GOTO_SETPOINT", 6), ("MOVE", 3), ("TURN", 3), ("DRIVE_OPEN_LOOP", 1),
             ("STOP", 1), ("CLEAR", 2), ("SET_GAINS", 5), ("SET_PARAMS", 2), ("HEARTBEAT", 1),
             ("GET_STATUS", 1), ("GET_GAINS", 1), ("PING", 1))
    names = [k for k, w in kinds for _ in range(w)]
    while True:
        t += rng.choice((1, 2, 3, 5, 10, 30, 60, 120, 250, 400, 700, 1000))
        if t >= script_ms - SETTLE_MS:
            break
        name = rng.choice(names)
        if name == "GOTO_SETPOINT":
            values = [rng.randint(0, 7), rng.randint(50, 600)]
        elif name == "MOVE":
            values = [rng.randint(-1500, 1500), rng.randint(50, 800)]
        elif name == "TURN":
            values = [rng.randint(-360, 360), rng.randint(20, 400)]
        elif name == "DRIVE_OPEN_LOOP":
            values = [rng.randint(-255, 255), rng.randint(-255, 255), rng.randint(0, 800)]
        elif name == "SET_GAINS":
            if rng.random() < 0.5:
                fuzzy = not fuzzy
            values = _gains(rng, fuzzy)
        elif name == "SET_PARAMS":
            values = _params(rng)
        elif name == "HEARTBEAT":
            values = [plan[0][2][0], rng.choice((0, 0, 200, 1000, 60000))]
        else:
            values = []
        plan.append((t, name, values))
    plant = {"tps_per_pwm": [rng.uniform(1.0, 2.5), rng.uniform(1.0, 2.5)],
             "deadband_pwm": rng.randint(0, 40)}
    # The host's HEARTBEAT (its period, at a random phase), as a present host
    # sends it: without it the link watchdog would stop every motion 250 ms
    # after the last command.
    from shared.protocol.messages import HEARTBEAT_PERIOD_MS
    beat = plan[0][0] + rng.randint(1, HEARTBEAT_PERIOD_MS)
    while beat < script_ms - SETTLE_MS:
        plan.append((beat, "HEARTBEAT", [plan[0][2][0], 0]))
        beat += HEARTBEAT_PERIOD_MS
    plan.sort(key=lambda p: p[0])
    return plan, plant


def _frame(seq, name, values):
    from shared.protocol import frame as fr
    from shared.protocol import messages as m
    spec = m.BY_NAME[name]
    return bytes(fr.encode_frame(m.COMMAND, seq, spec.msg_id, struct.pack(spec.layout, *values)))


def run_script(elf, seed, script_ms=SCRIPT_MS):
    """Runs one seeded script on the ELF; its control ticks' cycles (from the
    on-time start of their pass to motors_write's end), the passes' periods,
    the late ticks, and what came back."""
    from host.sim.avr.firmware_brain import FirmwareBrain
    plan, plant = random_script(seed, script_ms)
    brain = FirmwareBrain(elf, late="count")   # a late tick is what this measures
    edges = []
    read_edges = brain.sim.marker_edges

    def logged():
        got = read_edges()
        edges.extend(got)
        return got
    brain.sim.marker_edges = logged
    position = [0.0, 0.0]
    ticks = [0, 0]
    at = 0
    sent = bytearray()
    try:
        brain.step(0, 0, 0)
        for ms in range(1, script_ms + 1):
            while at < len(plan) and plan[at][0] <= ms:
                brain.write(b"\x00" + _frame((at + 1) & 0xFF, plan[at][1], plan[at][2]))
                at += 1
            for w, pwm in enumerate((brain.left_pwm, brain.right_pwm)):
                if abs(pwm) > plant["deadband_pwm"]:
                    position[w] += pwm * plant["tps_per_pwm"][w] / 1000.0
                ticks[w] = int(position[w])
            brain.step(ms, ticks[0], ticks[1])
            sent += brain.read()
        resets = brain.resets
        start = brain._t0
        late_ticks = brain.late_ticks
    finally:
        brain.close()
    result = _analyse(edges, brain.tick_marker, brain.control_marker, start, seed, resets, sent)
    result["late_ticks"] = late_ticks
    return result


def _late(rise, phase):
    """How many cycles after its on-time start (at phase in the millisecond) a
    pass started: within (-8,000, 8,000], so that the wake-up's jitter of a
    few cycles either way counts as it is."""
    return (rise - phase + CYCLES_PER_MS // 2 - 1) % CYCLES_PER_MS - (CYCLES_PER_MS // 2 - 1)


def _analyse(edges, tick, control, start, seed, resets, sent):
    """The control ticks from the markers' edges (see the module's docstring)."""
    passes = []          # (rise, fall, ran the brain)
    rise = None
    control_level = 0
    for cycle, marker, level in edges:
        if marker == control:
            control_level = level
        elif marker == tick:
            if level:
                rise = cycle
                control_level = 0
            elif rise is not None:
                passes.append((rise, cycle, bool(control_level)))
                rise = None
    controls = [p for p in passes if p[2] and p[0] >= start]
    # the phase at which a pass woken by the clock starts: the most common one
    phase = Counter(p[0] % CYCLES_PER_MS for p in controls).most_common(1)[0][0]
    cycles = []
    for rise, fall, _ in controls:
        cycles.append(fall - rise + _late(rise, phase))
    periods = [b[0] - a[0] for a, b in zip(controls, controls[1:])]
    from shared.protocol import frame as fr
    from shared.protocol import messages as m
    telemetry = replies = 0
    for frame in fr.FrameDecoder().feed(bytes(sent)):
        if frame.kind == m.TELEMETRY:
            telemetry += 1
        else:
            replies += 1
    worst = max(range(len(cycles)), key=cycles.__getitem__)
    w_rise, w_fall, _ = controls[worst]
    late = _late(w_rise, phase)
    before = [p for p in passes if w_rise - 2 * CYCLES_PER_MS <= p[0] < w_rise]
    return {"seed": seed, "control_tick_cycles": cycles, "periods": periods,
            "pulse_cycles": [f - r for r, f, _ in controls],
            "max_pulse_cycles": max(f - r for r, f, _ in controls),
            "worst_ms": (controls[worst][0] - start) // CYCLES_PER_MS, "resets": resets,
            "worst_late_cycles": late, "worst_pulse_cycles": w_fall - w_rise,
            "worst_before": [(r - w_rise, f - r, c) for r, f, c in before],
            "telemetry_frames": telemetry, "replies": replies,
            "longest_pass_cycles": max(f - r for r, f, _ in passes)}


def _run_one(job):
    elf, seed, script_ms = job
    r = run_script(elf, seed, script_ms)
    c = r["control_tick_cycles"]
    return {"seed": seed, "n": len(c), "max": max(c), "median_of_script": sorted(c)[len(c) // 2],
            "worst_ms": r["worst_ms"], "worst_late_cycles": r["worst_late_cycles"],
            "worst_pulse_cycles": r["worst_pulse_cycles"],
            "max_pulse_cycles": r["max_pulse_cycles"], "periods": (min(r["periods"]),
                                                                   max(r["periods"])),
            "resets": r["resets"], "telemetry_frames": r["telemetry_frames"],
            "late_ticks": r["late_ticks"],
            "longest_pass_cycles": r["longest_pass_cycles"], "cycles": c,
            "pulses": r["pulse_cycles"]}


def sweep(elf, seeds, script_ms=SCRIPT_MS, processes=None):
    """Runs a script per seed (in parallel processes); the control ticks'
    figures over all of them and the worst script's seed."""
    import multiprocessing
    import os
    import statistics
    jobs = [(str(elf), seed, script_ms) for seed in seeds]
    processes = processes or min(len(jobs), os.cpu_count() or 1)
    if processes > 1:
        with multiprocessing.get_context("fork").Pool(processes) as pool:
            results = pool.map(_run_one, jobs, chunksize=max(1, len(jobs) // (4 * processes)))
    else:
        results = [_run_one(job) for job in jobs]
    every = sorted(c for r in results for c in r["cycles"])
    pulses = sorted(c for r in results for c in r["pulses"])
    worst = max(results, key=lambda r: r["max"])
    worst_pulse = max(results, key=lambda r: r["max_pulse_cycles"])
    periods = [p for r in results for p in r["periods"]]
    return {"scripts": len(results), "script_ms": script_ms, "seeds": [seeds[0], seeds[-1]],
            "n": len(every), "min": every[0], "median": statistics.median(every),
            "max": every[-1], "worst_seed": worst["seed"], "worst_ms": worst["worst_ms"],
            "worst_late_cycles": worst["worst_late_cycles"],
            "worst_pulse_cycles": worst["worst_pulse_cycles"],
            "pass": {"min": pulses[0], "median": statistics.median(pulses), "max": pulses[-1],
                     "worst_seed": worst_pulse["seed"]},
            "period": {"min": min(periods), "max": max(periods)},
            "resets": sum(r["resets"] for r in results),
            "late_ticks": sum(r["late_ticks"] for r in results),
            "telemetry_frames": sum(r["telemetry_frames"] for r in results),
            "longest_pass_cycles": max(r["longest_pass_cycles"] for r in results)}
