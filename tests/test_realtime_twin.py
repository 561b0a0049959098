"""host/sim/realtime.py on a fake clock: after a stall the twin catches up
at most MAX_CATCH_UP_MS, says how long it stalled, and then runs at real time
(it once slipped the schedule the wrong way and ran flat out for good)."""
import random

from host.sim.build import make_twin
from host.sim.realtime import MAX_CATCH_UP_MS, RealTimeTwin


class FakeClock:
    def __init__(self):
        self.now_s = 100.0

    def __call__(self):
        return self.now_s


def test_after_a_stall_the_twin_resumes_at_real_time_and_says_so():
    clock = FakeClock()
    stalls = []
    realtime = RealTimeTwin(make_twin("flat", 0), clock=clock, on_stall=stalls.append)
    twin = realtime.twin
    clock.now_s += 0.15
    realtime.advance()
    assert twin.now_ms == 150 and stalls == []
    clock.now_s += 3.0                       # SIGSTOP for 3 s
    realtime.advance()
    assert twin.now_ms == 150 + MAX_CATCH_UP_MS and stalls == [3000 - MAX_CATCH_UP_MS]
    resumed_ms = twin.now_ms
    for _ in range(20):                      # then 20 ms a call: real time (to the
        before = twin.now_ms                 # whole ms the float clock rounds to)
        clock.now_s += 0.02
        realtime.advance()
        assert 19 <= twin.now_ms - before <= 21
    assert abs(twin.now_ms - resumed_ms - 400) <= 1
    assert stalls == [3000 - MAX_CATCH_UP_MS]


def test_random_stalls_never_make_the_twin_outrun_the_wall_clock():
    """A seeded sweep of call gaps (1 ms to 5 s): the twin's time never
    gains on the wall clock, and every gap beyond the catch-up is reported."""
    for seed in range(50):
        rnd = random.Random(seed)
        clock = FakeClock()
        stalls = []
        realtime = RealTimeTwin(make_twin("flat", seed), speed=rnd.choice((0.5, 1.0, 2.0)),
                                clock=clock, on_stall=stalls.append)
        start_s = clock.now_s
        for _ in range(40):
            gap_s = rnd.choice((0.001, 0.01, 0.05, rnd.uniform(0.2, 5.0)))
            before = realtime.twin.now_ms
            clock.now_s += gap_s
            realtime.advance()
            gained = realtime.twin.now_ms - before
            due = int(gap_s * 1000 * realtime.speed)
            assert gained <= max(due, 0) + 1, "seed %d" % seed
            assert gained >= min(due, MAX_CATCH_UP_MS) - 1, "seed %d" % seed
        wall_ms = (clock.now_s - start_s) * 1000 * realtime.speed
        assert realtime.twin.now_ms <= wall_ms + 1 - sum(stalls) + 1, "seed %d" % seed
