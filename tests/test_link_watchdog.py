"""The link watchdog, safe by default, on both brains: the Python robot
(shared/drive/robot.py) and the firmware ELF in simavr, each in the twin on
simulated time (tests/test_cosim.py's Rig: a real Session over SimTimePort).

docs/protocol.md 6.4: the first motion command (or HEARTBEAT) since boot
arms the watchdog and nothing disarms it; a motion runs at most the timeout
(HEARTBEAT's, else WATCHDOG_DEFAULT_MS = 250) past the last valid command
frame. Each case drives, then leaves the host silent in its own way, and
measures on the robot's own clock: the ms at which both motors read 0 (the
firmware's decoded from its timer and bridge pins) minus the robot's own
last_rx_ms (the firmware's read from its memory). It must be the timeout
exactly, the same on both brains.

The ways a host goes silent: it never sends HEARTBEAT; it sends one, then
nothing; it sends only garbage (random bytes and malformed frames); the line
echoes the robot's own frames back. The process-level case (the host
killed, its pty left open) is test_a_killed_host_leaves_a_stopped_robot.
"""
import os
import random
import select
import signal
import subprocess
import sys
import time

import pytest

from conftest import REPO_ROOT
from test_cosim import SESSION_ID, Rig, build_sketch, garbage
from host.link.session import Session
from shared.protocol import messages as m

DEFAULT_MS = m.WATCHDOG_DEFAULT_MS
SILENCE_LIMIT_MS = m.WATCHDOG_MAX_MS + 500
MOTIONS = (("DRIVE_OPEN_LOOP", (150, 150, 0)),       # "until told": the watchdog bounds it
           ("DRIVE_OPEN_LOOP", (-120, 90, 10000)),
           ("MOVE", (3000, 200)),
           ("TURN", (-360, 30)),
           ("GOTO_SETPOINT", (1, 100)))              # L: turns, then goes straight
FIRMWARE_SEEDS = 200     # the seeded sweep on the ELF too (simavr: ~40 ms a case)
PYTHON_SEEDS = 200


@pytest.fixture(scope="module")
def elf():
    return build_sketch()


def robot_field(twin, name):
    """last_rx_ms, watchdog_stops or state, from the brain's own memory."""
    robot = twin.brain.robot
    if robot is None:
        return twin.brain.field(name)
    return {"last_rx_ms": robot.endpoint.last_rx_ms, "watchdog_stops": robot.watchdog_stops,
            "state": robot.state}[name]


def start_motion(rig, motion):
    name, values = motion
    reply = rig.request(name, values)
    assert reply[0] == "ACK", reply
    assert robot_field(rig.twin, "state") in m.MOTION_STATES


def silence(rig, noise=None):
    """The host says nothing valid (noise(twin) may write bytes every ms)
    until both motors are at 0 and the motion is over: (the robot's ms at
    that step, its last_rx_ms)."""
    twin = rig.twin
    end_ms = twin.now_ms + SILENCE_LIMIT_MS
    while twin.now_ms < end_ms:
        if noise is not None:
            noise(twin)
        step_ms = twin.now_ms
        twin.run_ms(1)
        if (twin.brain.left_pwm == twin.brain.right_pwm == 0
                and robot_field(twin, "state") not in m.MOTION_STATES):
            return step_ms, robot_field(twin, "last_rx_ms")
    raise AssertionError("still moving %d ms into the silence" % SILENCE_LIMIT_MS)


def garbage_noise(seed):
    """Random bytes and malformed frames (test_cosim.garbage), a chunk every
    20 ms: nothing in them is a valid command of this version."""
    data = garbage(seed, 2000)
    chunks = [data[i:i + 60] for i in range(0, len(data), 60)]

    def noise(twin):
        if twin.now_ms % 20 == 0 and chunks:
            twin.write(chunks.pop(0))
    return noise


def echo_noise(twin):
    """A looped line: every byte the robot sends comes back to it."""
    out = twin.read()
    if out:
        twin.write(out)


def run_case(rig, timeout_ms, motion, how, seed=0):
    """One case: arm (or not) with HEARTBEAT(timeout_ms), start the motion,
    go silent `how`; returns (stop - last valid command frame, the timeout
    the robot should have used)."""
    if timeout_ms is not None:
        assert rig.request("HEARTBEAT", (SESSION_ID, timeout_ms))[0] == "ACK"
    if how == "echo":
        assert rig.request("SET_TELEMETRY", (100,))[0] == "ACK"  # frames to echo
    stops_before = robot_field(rig.twin, "watchdog_stops")
    start_motion(rig, motion)
    noise = {"quiet": None, "garbage": garbage_noise(seed), "echo": echo_noise}[how]
    stop_ms, last_rx_ms = silence(rig, noise)
    assert robot_field(rig.twin, "watchdog_stops") == stops_before + 1
    assert robot_field(rig.twin, "state") == m.STATE_STOPPED
    return stop_ms - last_rx_ms, timeout_ms or DEFAULT_MS


def draw_case(seed):
    rnd = random.Random(seed)
    # from 20 ms: a shorter timeout stops the motion before the ACK is back
    timeout_ms = rnd.choice((None, 0, rnd.randint(20, m.WATCHDOG_MAX_MS)))
    return (timeout_ms, rnd.choice(MOTIONS), rnd.choice(("quiet", "garbage", "echo")),
            rnd.choice(("flat", "hills", "bumps")))


@pytest.mark.parametrize("brain", ["python", "firmware"])
@pytest.mark.parametrize("how", ["quiet", "garbage", "echo"])
def test_no_heartbeat_ever_still_stops_at_the_default(brain, how, request):
    """HELLO, then a DRIVE with duration 0 ("until told") and never a
    HEARTBEAT: stopped 250 ms after the DRIVE, whatever noise follows."""
    rig = Rig(request.getfixturevalue("elf") if brain == "firmware" else None)
    try:
        waited_ms, expected_ms = run_case(rig, None, MOTIONS[0], how, seed=3)
        assert waited_ms == expected_ms == DEFAULT_MS
    finally:
        rig.close()


@pytest.mark.parametrize("brain", ["python", "firmware"])
def test_heartbeat_then_silence_stops_at_its_timeout_and_cannot_disarm(brain, request):
    """HEARTBEAT t shortens or lengthens the timeout (t = 0 is the default,
    not "off"), up to WATCHDOG_MAX_MS; a longer one is refused, and a
    HEARTBEAT 0 sent mid-motion leaves the motion guarded."""
    rig = Rig(request.getfixturevalue("elf") if brain == "firmware" else None)
    try:
        for timeout_ms in (40, m.WATCHDOG_MAX_MS, 0):
            waited_ms, expected_ms = run_case(rig, timeout_ms, MOTIONS[0], "quiet")
            assert waited_ms == expected_ms, timeout_ms
            assert rig.request("CLEAR")[0] == "ACK"
        reply = rig.request("HEARTBEAT", (SESSION_ID, m.WATCHDOG_MAX_MS + 1))
        assert reply[0] == "NACK" and reply[1][:2] == (m.ERR_OUT_OF_RANGE, 1)
        start_motion(rig, MOTIONS[2])
        assert rig.request("HEARTBEAT", (SESSION_ID, 0))[0] == "ACK"
        stop_ms, last_rx_ms = silence(rig)
        assert stop_ms - last_rx_ms == DEFAULT_MS
    finally:
        rig.close()


def test_a_seeded_sweep_stops_every_motion_at_its_timeout_on_the_python_brain():
    """200 seeded cases: timeout (none, 0, 1..max), motion, course and
    noise drawn; the worst seed is printed."""
    worst = (-1, None)
    for seed in range(PYTHON_SEEDS):
        timeout_ms, motion, how, course = draw_case(seed)
        rig = Rig(None, course=course, seed=seed)
        try:
            waited_ms, expected_ms = run_case(rig, timeout_ms, motion, how, seed)
        finally:
            rig.close()
        assert waited_ms == expected_ms, "seed %d: %r" % (seed, draw_case(seed))
        worst = max(worst, (waited_ms, seed))
    print("python brain: longest %d ms past the last valid frame (seed %d)" % worst)


def test_the_seeded_sweep_gives_the_same_stops_on_the_firmware(elf):
    """The sweep's first seeds on the ELF in simavr: the same stop, to the
    ms, as the Python brain's."""
    for seed in range(FIRMWARE_SEEDS):
        timeout_ms, motion, how, course = draw_case(seed)
        results = []
        for firmware in (elf, None):
            rig = Rig(firmware, course=course, seed=seed)
            try:
                results.append(run_case(rig, timeout_ms, motion, how, seed))
            finally:
                rig.close()
        assert results[0] == results[1], "seed %d: %r" % (seed, draw_case(seed))
        assert results[0][0] == results[0][1], "seed %d: %r" % (seed, draw_case(seed))


def test_a_host_that_keeps_beating_is_never_stopped(elf):
    """The reverse: a present host (the session's heartbeat on simulated
    time, tests/test_cosim.py's Rig clock) gets a long move to its end."""
    for firmware in (elf, None):
        rig = Rig(firmware)
        try:
            start_motion(rig, ("MOVE", (600, 150)))
            rig.clock.sleep(5.0)                 # HEARTBEAT every 80 ms, nothing else
            status = rig.session.status()
            assert status["state"] == m.STATE_IDLE and status["watchdog_stops"] == 0
            assert abs(status["x_mm"] - 600) < 20
        finally:
            rig.close()


def read_until(proc, text, timeout_s):
    """proc's stdout (unbuffered bytes) up to and including `text`; fails
    after timeout_s: a test never hangs on a pipe."""
    seen = b""
    deadline = time.monotonic() + timeout_s
    while text.encode() not in seen:
        left_s = deadline - time.monotonic()
        ready, _, _ = select.select([proc.stdout], [], [], max(0.0, left_s))
        assert ready and left_s > 0, "no %r within %.0f s: %r" % (text, timeout_s, seen)
        chunk = os.read(proc.stdout.fileno(), 4096)
        assert chunk, "the process ended before %r: %r" % (text, seen)
        seen += chunk
    return seen.decode(errors="replace")


@pytest.mark.parametrize("brain", ["python", "firmware"])
def test_a_killed_host_leaves_a_stopped_robot(brain, request):
    """The pulled cable, as processes: `alex twin --pty` (paced to the wall
    clock), `alex console` on its pty sends DRIVE 150 150 0 ("until told")
    with its heartbeat running, and is killed with SIGKILL (no STOP on
    close, no goodbye). A second host that connects afterwards finds the
    robot STOPPED by its watchdog, motors at 0. (The 250 ms bound itself is
    measured above on the robot's clock; this is the same rule end to end.)"""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    twin_args = [sys.executable, "-m", "host", "twin", "--pty"]
    if brain == "firmware":
        twin_args += ["--firmware", str(request.getfixturevalue("elf"))]
    twin = subprocess.Popen(twin_args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=str(REPO_ROOT), env=env)
    console = None
    try:
        path = read_until(twin, "\n", 60).strip()
        assert path.startswith("/dev/"), path
        console = subprocess.Popen([sys.executable, "-m", "host", "console", path],
                                   stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, cwd=str(REPO_ROOT), env=env,
                                   bufsize=0)
        console.stdin.write(b"drive 150 150 0\n")
        assert "ok" in read_until(console, "ok\n", 60)
        console.send_signal(signal.SIGKILL)
        console.wait(timeout=10)
        time.sleep(1.0)         # robot time for the watchdog (it needs 0.25 s)
        with Session(path, timeout_s=1.0, heartbeat_s=0) as session:
            status = session.status()
        assert status["state_name"] == "STOPPED", status
        assert status["watchdog_stops"] == 1, status
    finally:
        if console is not None and console.poll() is None:
            console.kill()
        twin.send_signal(signal.SIGTERM)
        try:
            twin.wait(timeout=20)
        finally:
            if twin.poll() is None:
                twin.kill()
