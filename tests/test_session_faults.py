"""A seeded fault injector between host and peer: the session keeps working,
nothing runs twice, and it recovers within one frame when the faults stop.
(The >= 10^6-frame measurement is tools/bench/bench_link_faults.py; this
runs its code on a smaller seeded sample.)"""
import importlib.util
import time

import pytest

from conftest import REPO_ROOT
from host.link import LinkTimeout, NackError, Session
from host.link.faults import FaultInjector
from host.sim.loop_peer import open_loop_peer


def faulty_session(seed, rate, **options):
    to_peer = FaultInjector.uniform(seed, rate)
    to_host = FaultInjector.uniform(seed + 1, rate)
    port = open_loop_peer(to_peer_faults=to_peer, to_host_faults=to_host)
    options.setdefault("heartbeat_s", 0)
    robot = Session(port=port, timeout_s=0.05, retries=8, connect_timeout_s=3, **options)
    return port, robot, to_peer, to_host


@pytest.mark.parametrize("seed", [1, 2])
def test_commands_get_through_faults_and_none_runs_twice(seed):
    port, robot, to_peer, to_host = faulty_session(seed, 0.004)
    executed = []
    port.alex_peer.responder.on_command = lambda name, values, reply: executed.append(
        (name, values))
    ok = failed = 0
    with robot:
        for rate in range(1, 151):  # each SET_TELEMETRY carries a unique value
            try:
                robot.request("SET_TELEMETRY", (rate,))
                ok += 1
            except (LinkTimeout, NackError):
                failed += 1
        rates = [values[0] for name, values in executed if name == "SET_TELEMETRY"]
        assert len(rates) == len(set(rates)), "a command ran twice"
        assert ok >= 145
        faults = sum(to_peer.counts.values()) + sum(to_host.counts.values())
        assert faults > 20, "the injector did not inject"
        assert robot.stats.retries > 0
        stats = robot.link_stats()
        assert stats["resyncs"] > 0
        # The faults stop: the very next command succeeds at its first attempt.
        to_peer.enabled = to_host.enabled = False
        robot.request("SET_TELEMETRY", (0,))
        time.sleep(0.05)
        retries = robot.stats.retries
        for _ in range(20):  # a generous timeout: this checks faults, not latency
            robot.request("PING", timeout_s=1.0)
        assert robot.stats.retries == retries
    port.alex_peer.close()


def test_telemetry_recovers_within_one_frame_after_faults_stop():
    port, robot, to_peer, to_host = faulty_session(7, 0.01)
    to_peer.enabled = False
    seqs = []
    robot.on_telemetry = lambda sample: seqs.append(sample["seq"])
    peer = port.alex_peer
    with robot:
        robot.set_telemetry(200)
        time.sleep(0.5)
        assert robot.stats.lost_telemetry > 0
        with peer.realtime.lock:  # between two telemetry frames
            to_host.enabled = False
            first_clean = peer.responder.endpoint.telemetry_seq
            received_before = len(seqs)
        time.sleep(0.4)
        robot.set_telemetry(0)
        time.sleep(0.05)
    peer.close()
    after = seqs[received_before:]
    last = peer.responder.endpoint.telemetry_seq - 1
    expected = [(first_clean + i) & 0xFF for i in range(1, (last - first_clean) % 256 + 1)]
    assert len(expected) > 50
    # At most the first clean frame may be lost (merged with a corrupted tail).
    assert [s for s in after if s != first_clean][-len(expected):] == expected


def test_heavy_faults_fail_cleanly_with_a_timeout_not_a_hang():
    port, robot, to_peer, to_host = faulty_session(9, 0.0)
    with robot:
        to_peer.rates["drop"] = 1.0  # the cable is cut mid-session
        started = time.monotonic()
        with pytest.raises(LinkTimeout):
            robot.ping()
        assert time.monotonic() - started < 1.0
    port.alex_peer.close()


def load_bench():
    path = REPO_ROOT / "tools" / "bench" / "bench_link_faults.py"
    spec = importlib.util.spec_from_file_location("bench_link_faults", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_seeded_sample_of_the_fault_benchmark():
    bench = load_bench()
    faults, classic, _ = bench.run_faults((12345, 27000, False, False))
    for kind in bench.BIT_CLASSES:
        assert faults[kind]["trials"] == 3000
        assert faults[kind]["undetected"] == 0, kind
    for kind in bench.CLASSES:
        assert faults[kind]["undetected"] == 0, kind
        assert faults[kind]["next2_lost"] == 0, kind
        assert faults[kind]["next1_lost_delimited"] == 0, kind
    assert faults["truncate"]["next1_lost"] > 0  # truncation does merge with the next frame
    led, _, _ = bench.run_faults((12345, 9000, False, True))  # ...unless a 0x00 comes first
    for kind in bench.CLASSES:
        assert led[kind]["undetected"] == 0 and led[kind]["next1_lost"] == 0, kind
    garbage = bench.run_garbage((54321, 30000))
    assert garbage["accepted"] == 0 and garbage["stream_accepted"] == 0
