"""A seeded fault injector: what a flaky USB cable or a noisy UART does to a
byte stream. apply() transforms one chunk; the same seed gives the same faults.

Kinds (each a probability):
  flip      per byte: one random bit flips
  drop      per byte: the byte is lost
  duplicate per byte: the byte arrives twice
  garbage   per chunk: 1..garbage_max random bytes are inserted at a random place
  truncate  per chunk: the chunk is cut short at a random place
  burst     per chunk: a burst of 2..burst_bits bits, first and last flipped,
            those between flipped at random, in UART order (LSB first)
"""
import random


class FaultInjector:
    KINDS = ("flip", "drop", "duplicate", "garbage", "truncate", "burst")

    def __init__(self, seed=0, flip=0.0, drop=0.0, duplicate=0.0, garbage=0.0,
                 truncate=0.0, burst=0.0, garbage_max=20, burst_bits=16):
        self.rng = random.Random(seed)
        self.rates = {"flip": flip, "drop": drop, "duplicate": duplicate,
                      "garbage": garbage, "truncate": truncate, "burst": burst}
        self.garbage_max = garbage_max
        self.burst_bits = burst_bits
        self.enabled = True
        self.counts = dict((kind, 0) for kind in self.KINDS)

    @classmethod
    def uniform(cls, seed, rate):
        """Every kind at once; per-byte kinds at rate, per-chunk kinds at 10x rate."""
        return cls(seed, flip=rate, drop=rate, duplicate=rate, garbage=10 * rate,
                   truncate=10 * rate, burst=10 * rate)

    def apply(self, data):
        if not self.enabled or not data:
            return bytes(data)
        rng = self.rng
        rates = self.rates
        out = bytearray()
        per_byte = rates["flip"] or rates["drop"] or rates["duplicate"]
        if per_byte:
            for byte in data:
                if rng.random() < rates["drop"]:
                    self.counts["drop"] += 1
                    continue
                if rng.random() < rates["flip"]:
                    byte ^= 1 << rng.randrange(8)
                    self.counts["flip"] += 1
                out.append(byte)
                if rng.random() < rates["duplicate"]:
                    out.append(byte)
                    self.counts["duplicate"] += 1
        else:
            out.extend(data)
        if out and rng.random() < rates["burst"]:
            flip_burst(out, rng, rng.randrange(2, self.burst_bits + 1))
            self.counts["burst"] += 1
        if rng.random() < rates["garbage"]:
            at = rng.randrange(len(out) + 1)
            junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, self.garbage_max + 1)))
            out[at:at] = junk
            self.counts["garbage"] += 1
        if out and rng.random() < rates["truncate"]:
            del out[rng.randrange(len(out)):]
            self.counts["truncate"] += 1
        return bytes(out)


def flip_burst(buffer, rng, length_bits, start_bit=None):
    """Flips a burst of length_bits in buffer (bit i of the stream is bit
    i % 8 of byte i // 8: the order a UART sends them). The first and last bits
    always flip; the ones between flip with probability 1/2."""
    total = len(buffer) * 8
    length_bits = min(length_bits, total)
    if start_bit is None:
        start_bit = rng.randrange(total - length_bits + 1)
    for offset in range(length_bits):
        if offset in (0, length_bits - 1) or rng.random() < 0.5:
            bit = start_bit + offset
            buffer[bit // 8] ^= 1 << (bit % 8)
    return start_bit
