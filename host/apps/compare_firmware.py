"""`alex compare --firmware ELF`: the controller matrix with the firmware in
simavr as the brain (host/sim/avr/firmware_brain.py).

A run is compare.run_course's, through the protocol: a fresh twin with the
ELF in the slot; SET_GAINS with the configuration's gains and MOVE the
course's length go over the simulated UART (a Session on the control
period's grid, sim_port.py); the motion is followed in the firmware's own
memory at every control tick (the same fields compare.py reads from the
Python brain), with no further link traffic. The metrics are compare.py's,
and for one configuration and course they are the Python brain's
(tests/test_cosim.py): only sim_ms differs, as the boot and the UART put the
MOVE a few ticks later. The firmware's loop structure is compiled in
(per_wheel), so the `single` configurations are not run; the `tuned` gains
are the 4-step method's on the Python brain. A run is about 15x real time
against the Python brain's ~100x: choose --courses accordingly.
"""

from host.link import Session
from host.apps import compare
from host.sim.avr.firmware_brain import FirmwareBrain
from host.sim.sim_port import SimTimePort
from host.sim.twin import Twin
from shared.drive.config import CONTROL_PERIOD_MS
from shared.protocol.messages import HEARTBEAT_PERIOD_MS, STATE_MOVING

SESSION_ID = 1


def firmware_configurations(tuned):
    return [c for c in compare.matrix_configurations(tuned) if c.structure == "per_wheel"]


def run_with_heartbeat(twin, session, done, timeout_ms):
    """twin.run_until(done, timeout_ms), done checked every ms, with the
    session's HEARTBEAT every heartbeat period of simulated time: the link
    watchdog guards every motion, so a motion runs only while a host is
    there (compare.py's Python runs start the motion on the brain itself,
    with no link to watch)."""
    beat_ms = HEARTBEAT_PERIOD_MS
    end_ms = twin.now_ms + timeout_ms
    while twin.now_ms < end_ms:
        if twin.run_until(done, min(beat_ms, end_ms - twin.now_ms), chunk_ms=1):
            return True
        session.beat()
    return done(twin)


def run_course(configuration, kind, cseed, speed_mm_s, elf):
    course = compare.make_course(kind, cseed)
    twin = Twin(None, course, cseed, FirmwareBrain(elf))
    brain = twin.brain
    try:
        compare.share_terrain(twin.plant, (kind, cseed))
        port = SimTimePort(twin, grid_ms=CONTROL_PERIOD_MS)
        session = Session(port=port, heartbeat_s=0, boot_wait_s=0, timeout_s=1.0, retries=1,
                          auto_reconnect=False, session_id=SESSION_ID)
        session.open()
        session.request("SET_GAINS", configuration.gains.to_wire())
        twin.run_ms(compare.START_MS)
        distance = int(round(course.length_mm))
        rec = {"peak": 0, "max_mean": 0.0, "ref_done_ms": None, "end_ms": None}
        f = brain.field

        def on_tick(tw):
            if rec["end_ms"] is not None:
                return
            rec["peak"] = max(rec["peak"], abs(brain.left_pwm), abs(brain.right_pwm))
            if f("state") != STATE_MOVING:
                rec["end_ms"] = tw.now_ms       # the tick the motion ended on
            else:
                mean = (f("left_sign") * (f("last_left") - f("start_left"))
                        + f("right_sign") * (f("last_right") - f("start_right"))) / 2.0
                rec["max_mean"] = max(rec["max_mean"], mean)
                if rec["ref_done_ms"] is None and f("profile_done"):
                    rec["ref_done_ms"] = tw.now_ms

        session.move(distance, speed_mm_s)
        twin.on_tick = on_tick
        timeout = int(1000 * distance / speed_mm_s) + 20000
        run_with_heartbeat(twin, session, lambda tw: rec["end_ms"] is not None, timeout)
        state = f("state")
        twin.on_tick = None
        # at rest REST_MS after that tick, as compare.run_lockstep counts it
        end_ms = twin.now_ms if rec["end_ms"] is None else rec["end_ms"]
        twin.run_ms(end_ms + compare.REST_MS - twin.now_ms)
        out = compare.run_metrics(twin, kind, cseed, distance, state, f("target_ticks"),
                                  f("last_left") - f("start_left"),
                                  f("last_right") - f("start_right"), rec)
        out["late_ticks"] = brain.late_ticks
        session.close()             # after the measurement: closing talks to the robot
        return out
    finally:
        brain.close()


def _work(task):
    index, configuration, kind, cseed, speed, elf = task
    return index, kind, run_course(configuration, kind, cseed, speed, elf)


def run_matrix(elf, n, seed=0, jobs=1, speed_mm_s=compare.RUN_SPEED_MM_S, progress=True,
               tuned=None):
    """compare.run_matrix's result, every run on the firmware."""
    tuned = tuned or compare.tune.tuned_gains()
    configurations = firmware_configurations(tuned) + [compare.default_configuration()]
    results = compare.run_courses(configurations, compare.course_plan(n, seed), _work,
                                  (speed_mm_s, str(elf)), jobs, progress)
    summaries = []
    for configuration, runs in zip(configurations, results):
        summary = compare.summarise(configuration, runs)
        summary["late_ticks"] = sum(r["late_ticks"] for r in runs)
        summaries.append(summary)
    return {"courses": n, "seed": seed, "speed_mm_s": speed_mm_s, "brain": "firmware",
            "firmware": str(elf), "course_kinds": list(compare.COURSE_KINDS),
            "runs": summaries[:-1], "default": summaries[-1],
            "tuned_gains": {"forward": list(tuned[0]), "steering": list(tuned[1]),
                            "method": "four_step on flat, per_wheel (on the Python brain)"}}
