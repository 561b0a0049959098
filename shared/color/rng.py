"""A seeded generator that gives the same numbers on CPython and MicroPython,
so a benchmark or a twin run is reproducible on both (xorshift32)."""
import math

MASK32 = 0xFFFFFFFF


class Rng:
    def __init__(self, seed=1):
        self._state = (seed & MASK32) or 0x9E3779B9
        self._spare_gauss = None

    def next_u32(self):
        x = self._state
        x ^= (x << 13) & MASK32
        x ^= x >> 17
        x ^= (x << 5) & MASK32
        self._state = x
        return x

    def uniform(self, low=0.0, high=1.0):
        return low + (high - low) * (self.next_u32() / 4294967296.0)

    def gauss(self, mean=0.0, sigma=1.0):
        # Box-Muller gives two values; keep the second for the next call.
        if self._spare_gauss is not None:
            z = self._spare_gauss
            self._spare_gauss = None
            return mean + sigma * z
        u1 = (self.next_u32() + 1) / 4294967297.0
        u2 = self.next_u32() / 4294967296.0
        radius = math.sqrt(-2.0 * math.log(u1))
        self._spare_gauss = radius * math.sin(2.0 * math.pi * u2)
        return mean + sigma * radius * math.cos(2.0 * math.pi * u2)

    def choice(self, items):
        return items[self.next_u32() % len(items)]
