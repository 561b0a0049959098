"""TCS3200 / TCS230 colour sensor driver, by GPIO edge timing.

The sensor outputs a 50 % duty square wave whose frequency is proportional to
the light on the selected photodiodes. We time N whole periods from rising
edge timestamps (the HAL's edge_times_us, from kernel timestamps on a Pi):
N adapts to the signal so a reading takes about `budget_us` whatever the
colour, and every wait has a deadline, so no signal means SensorTimeout in
bounded time, never a hang.

    sensor = TCS3200(hal, s0=17, s1=27, s2=22, s3=23, out=24)
    reading = sensor.read()          # ColorReading of four ChannelReadings
    reading.r.frequency_hz, reading.r.period_us, reading.time_us

Periods are in µs, the unit of the seed's Tab 4.1.
"""
from collections import namedtuple

from shared.errors import AlexError

# --- datasheet (TAOS TCS3200, TCS230) ------------------------------------
# S0, S1: output frequency scaling
SCALING_PINS = {0: (0, 0), 2: (0, 1), 20: (1, 0), 100: (1, 1)}    # 0 = power down
# S2, S3: photodiode filter
FILTER_PINS = {"r": (0, 0), "b": (0, 1), "clear": (1, 0), "g": (1, 1)}
CHANNELS = ("r", "g", "b", "clear")
FULL_SCALE_HZ_AT_100 = 600000      # typical full-scale output frequency at 100 %
# After S2/S3 change the output is valid after one period + 1 µs, so the first
# edge after a change may end a short period: it starts the timing, never ends one.
SETTLE_EDGES = 1

# --- driver choices ------------------------------------------------------
DEFAULT_SCALING_PERCENT = 20       # 1.7-30 kHz on Tab 4.1's cards: easy to time
DEFAULT_BUDGET_US = 5000           # per channel: 4 channels well inside 30 ms
MIN_PERIODS = 4                    # a median needs a few
MAX_PERIODS = 64                   # enough to average jitter; bounds CPU on bright cards
# A dark card at 20 % is ~1.7 kHz; below MIN_FREQUENCY_HZ we stop waiting.
MIN_FREQUENCY_HZ_AT_20 = 100
# A period over 1.5x the typical one is a missed edge, one under 0.5x a glitch's
# piece, only where half a period is RESOLVE_SPREADS times the periods' own
# spread (jitter): with Pi-like 5 µs jitter on a 8 µs period, 0.5x and 2x
# periods are ordinary jitter. At 3 spreads jitter alone crosses the line about
# once in 4,000 periods.
RESOLVE_SPREADS = 3
MIN_SPREAD_US = 1.0                # the 1 µs tick: no spread is resolved below it
RANGE_MARGIN = 1.2                 # above 1.2 x full scale it is not this sensor's signal

ChannelReading = namedtuple("ChannelReading", ("channel", "frequency_hz", "period_us", "periods",
                                               "rejected"))
ColorReading = namedtuple("ColorReading", ("r", "g", "b", "clear", "time_us"))


class SensorTimeout(AlexError):
    """No (or too few) edges from the sensor within the deadline."""


class SensorRangeError(AlexError):
    """A frequency outside what a TCS3200 at this scaling can produce."""


def median(values):
    ordered = sorted(values)
    n = len(ordered)
    middle = n // 2
    if n % 2:
        return ordered[middle]
    return (ordered[middle - 1] + ordered[middle]) / 2


def period_from_periods(periods_us):
    """(period in µs, periods rejected) from consecutive edge-to-edge periods.

    The span from the first to the last edge over the number of true periods in
    it: edge jitter then only enters at the two ends (error ~ sqrt(2) * jitter /
    span), where averaging the periods inside a window, or taking their median,
    is biased once jitter is a fair part of the period. A missed edge counts as
    the periods it covers (round(p / typical)); a glitch's short piece counts as
    none, and such pieces at the ends are cut off the span. Those are only told
    apart from jitter when half a period is RESOLVE_SPREADS times the periods'
    spread; below that every edge counts once, which is right unless edges are
    lost (each then costs 1/N)."""
    typical_us = median(periods_us)
    if typical_us <= 0:
        return 0.5, 0          # edges closer than the clock resolves
    spread_us = 1.4826 * median([abs(p - typical_us) for p in periods_us])    # robust sigma
    if spread_us < MIN_SPREAD_US:
        spread_us = MIN_SPREAD_US
    resolvable = 0.5 * typical_us > RESOLVE_SPREADS * spread_us
    counts = []
    for p in periods_us:
        if resolvable and (p > 1.5 * typical_us or p < 0.5 * typical_us):
            counts.append(int(p / typical_us + 0.5))
        else:
            counts.append(1)
    first, last = 0, len(counts)
    while first < last and counts[first] == 0:      # a glitch's piece before the first edge
        first += 1
    while last > first and counts[last - 1] == 0:
        last -= 1
    true_periods = sum(counts[first:last])
    if true_periods == 0:
        return float(typical_us), len(periods_us)
    rejected = sum(1 for c in counts if c != 1)
    return sum(periods_us[first:last]) / true_periods, rejected


def mean_reading(readings):
    """One ColorReading from several: each channel's frequency is the mean of
    theirs (independent noise falls by sqrt(n)), periods and time add up."""
    n = len(readings)
    channels = []
    for index in range(4):
        parts = [r[index] for r in readings]
        frequency_hz = sum(p.frequency_hz for p in parts) / n
        channels.append(ChannelReading(parts[0].channel, frequency_hz, 1e6 / frequency_hz,
                                       sum(p.periods for p in parts),
                                       sum(p.rejected for p in parts)))
    return ColorReading(channels[0], channels[1], channels[2], channels[3],
                        sum(r.time_us for r in readings))


def hz_tuple(reading):
    """(r, g, b, clear) frequencies of a ColorReading."""
    return (reading.r.frequency_hz, reading.g.frequency_hz, reading.b.frequency_hz,
            reading.clear.frequency_hz)


class TCS3200:
    def __init__(self, hal, s0, s1, s2, s3, out, scaling_percent=DEFAULT_SCALING_PERCENT,
                 budget_us=DEFAULT_BUDGET_US, min_frequency_hz=None):
        self.hal = hal
        self.pin_numbers = {"s0": s0, "s1": s1, "s2": s2, "s3": s3, "out": out}
        self._s0 = hal.Pin(s0, hal.Pin.OUT, 0)
        self._s1 = hal.Pin(s1, hal.Pin.OUT, 0)
        self._s2 = hal.Pin(s2, hal.Pin.OUT, 0)
        self._s3 = hal.Pin(s3, hal.Pin.OUT, 0)
        self._out = hal.Pin(out, hal.Pin.IN)
        self.budget_us = budget_us
        self._min_frequency_hz = min_frequency_hz
        self._filter = None
        self.set_scaling(scaling_percent)

    def set_scaling(self, percent):
        if percent not in SCALING_PINS:
            raise ValueError("TCS3200 scaling is 0 (power down), 2, 20 or 100 %%, not %r" % (percent,))
        s0, s1 = SCALING_PINS[percent]
        self._s0.value(s0)
        self._s1.value(s1)
        self.scaling_percent = percent

    def power_down(self):
        self.set_scaling(0)

    @property
    def full_scale_hz(self):
        return FULL_SCALE_HZ_AT_100 * self.scaling_percent / 100

    @property
    def min_frequency_hz(self):
        if self._min_frequency_hz is not None:
            return self._min_frequency_hz
        return MIN_FREQUENCY_HZ_AT_20 * self.scaling_percent / 20

    def select(self, channel):
        if channel not in FILTER_PINS:
            raise ValueError("TCS3200 channel is one of %s, not %r" % (", ".join(CHANNELS), channel))
        if channel != self._filter:
            s2, s3 = FILTER_PINS[channel]
            self._s2.value(s2)
            self._s3.value(s3)
            self._filter = channel

    def _edges(self, count, timeout_us, channel):
        stamps = self.hal.edge_times_us(self._out, count, timeout_us)
        if len(stamps) < count:
            self._no_signal(channel, len(stamps), timeout_us)
        return stamps

    def _no_signal(self, channel, seen, timeout_us):
        out = self.pin_numbers["out"]
        if self.scaling_percent == 0:
            raise SensorTimeout("no signal from the TCS3200 on the %s channel: the sensor is "
                                "powered down (S0=S1=LOW): call set_scaling(20)" % channel)
        slowest = "below the %g Hz this driver waits for at %d %% scaling" % (
            self.min_frequency_hz, self.scaling_percent)
        if seen:
            # edges do come, just too few: a present but slow signal, not a fault
            raise SensorTimeout(
                "signal too slow on the %s channel: %d edges in %.1f ms, %s: a very dark card "
                "or a weak light; use a brighter LED, a higher scaling (100 %%), or a lower "
                "min_frequency_hz" % (channel, seen, timeout_us / 1000, slowest))
        if self._out.value():
            why = ("OUT (GPIO%d) is stuck HIGH: check for a short to 3.3 V, or that OE is "
                   "tied LOW (or the signal is %s)" % (out, slowest))
        else:
            why = ("OUT (GPIO%d) stays LOW: check the sensor's power and its wire to GPIO%d, and "
                   "that its LEDs are lit" % (out, out))
        raise SensorTimeout("no signal from the TCS3200 on the %s channel: %d edges in %.1f ms. %s"
                            % (channel, seen, timeout_us / 1000, why))

    def read_channel(self, channel):
        """One channel: frequency (Hz) and period (µs) from N timed periods."""
        if self.scaling_percent == 0:
            self._no_signal(channel, 0, 0)
        self.select(channel)
        hal = self.hal
        longest_period_us = 1e6 / self.min_frequency_hz
        # The settle edge plus two periods give a first estimate of the period.
        first = self._edges(SETTLE_EDGES + 2, (SETTLE_EDGES + 3) * longest_period_us, channel)
        first_periods = [hal.ticks_diff(first[i + 1], first[i]) for i in range(SETTLE_EDGES, len(first) - 1)]
        estimate_us = max(median(first_periods), 1)
        wanted = int(self.budget_us // estimate_us)
        wanted = MIN_PERIODS if wanted < MIN_PERIODS else MAX_PERIODS if wanted > MAX_PERIODS else wanted
        more = self._edges(wanted - 1, 2 * wanted * estimate_us + longest_period_us, channel)
        stamps = first[SETTLE_EDGES:] + more
        periods = [hal.ticks_diff(stamps[i + 1], stamps[i]) for i in range(len(stamps) - 1)]
        period_us, rejected = period_from_periods(periods)
        frequency_hz = 1e6 / period_us
        if frequency_hz > self.full_scale_hz * RANGE_MARGIN:
            raise SensorRangeError(
                "the %s channel reads %.0f Hz, above the TCS3200's %.0f Hz full scale at %d %%: "
                "that is interference on GPIO%d (check the wiring and ground) or the scaling pins "
                "are not wired as configured" % (channel, frequency_hz, self.full_scale_hz,
                                                 self.scaling_percent, self.pin_numbers["out"]))
        return ChannelReading(channel, frequency_hz, period_us, len(periods) - rejected, rejected)

    def read(self):
        """R, G, B and clear, and how long the whole reading took (µs)."""
        hal = self.hal
        start = hal.ticks_us()
        r = self.read_channel("r")
        g = self.read_channel("g")
        b = self.read_channel("b")
        clear = self.read_channel("clear")
        return ColorReading(r, g, b, clear, hal.ticks_diff(hal.ticks_us(), start))
