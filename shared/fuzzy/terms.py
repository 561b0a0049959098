"""Membership functions: every supported shape is a trapezoid a <= b <= c <= d.

trimf [a b c] is the trapezoid (a, b, b, c); a shoulder at the end of a
universe is a trapezoid whose a == b (left) or c == d (right), or a triangle
whose foot lies outside the universe, as MATLAB's default 7-set partition has.
"""
import math

from shared.errors import AlexError


class FuzzyError(AlexError):
    """A fuzzy system is ill-formed (bad set, bad rule, bad .fis line)."""


SHAPES = {"trimf": 3, "trapmf": 4}
# Ranges and set parameters beyond +-1e100 are refused: the exact centroid
# integrates x * x over the universe, which passes the largest float (~1.8e308)
# from about 1e154 on, and would print an infinite result.
VALUE_LIMIT = 1e100


class Term:
    def __init__(self, name, shape, params):
        if shape not in SHAPES:
            raise FuzzyError(f"unknown membership function type '{shape}' for set '{name}' "
                             f"(supported: {', '.join(sorted(SHAPES))})")
        if len(params) != SHAPES[shape]:
            raise FuzzyError(f"{shape} needs {SHAPES[shape]} parameters, set '{name}' has "
                             f"{len(params)}")
        params = [float(p) for p in params]
        for p in params:
            if not math.isfinite(p):
                raise FuzzyError(f"set '{name}': parameters must be finite numbers, got {params}")
            if not -VALUE_LIMIT <= p <= VALUE_LIMIT:
                raise FuzzyError(f"set '{name}': parameters must lie within +-{VALUE_LIMIT:g}, "
                                 f"got {params}")
        for i in range(len(params) - 1):
            if params[i] > params[i + 1]:
                raise FuzzyError(f"set '{name}': {shape} parameters must be non-decreasing, "
                                 f"got {params}")
        self.name = name
        self.shape = shape
        self.params = params
        if shape == "trimf":
            self.a, self.b, self.c, self.d = params[0], params[1], params[1], params[2]
        else:
            self.a, self.b, self.c, self.d = params
        if self.a == self.d:
            raise FuzzyError(f"set '{name}' has zero width: {params}")

    def grade(self, x):
        """Membership of x in [0, 1]; a vertical edge belongs to the set."""
        if x < self.a or x > self.d:
            return 0.0
        if x < self.b:
            return (x - self.a) / (self.b - self.a)
        if x <= self.c:
            return 1.0
        return (self.d - x) / (self.d - self.c)

    def peak(self):
        """The middle of the plateau: where the set is most itself."""
        return (self.b + self.c) / 2

    def __repr__(self):
        return f"Term({self.name!r}, {self.shape!r}, {self.params})"
