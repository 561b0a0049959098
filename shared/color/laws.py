"""Distance laws: how the light a card reflects into the TCS3200 falls off
between two recorded distances (Tab 4.1's 2 and 8 cm, or the distances of
`alex color learn`).

Two readings of one channel fix a law's two parameters, so every law passes
through both; they differ in between (and beyond). Each law is written as
"T(level) is linear in X(distance)", which is how it is fitted and how it
interpolates:

    name           form                      T(level)         X(d)
    offset-square  A / (d + d0)^2            level^-1/2       d       (softened inverse square)
    square-stray   A / d^2 + C               level            1/d^2   (inverse square + a constant part)
    disc           A / (d^2 + s^2)           1 / level        d^2     (on-axis irradiance of a
                                                                        Lambertian disc of radius s)
    inverse        A / (d + d0)              1 / level        d       (1/d: period linear in distance)
    exponential    A * exp(-d / L)           ln(level)        d       (attenuation length L)

offset-square is the law the project started with (and the sensor model's
default). Nobody knows which of these a given TCS3200 module, lens and LED
follow in a given maze, so the default classifier is built to hold for all of
them, and the benchmark measures it on each.
"""
import math

LAW_NAMES = ("offset-square", "square-stray", "disc", "inverse", "exponential")
DEFAULT_LAW = "offset-square"
TINY = 1e-12


def check_law(name):
    if name not in LAW_NAMES:
        raise ValueError("no distance law %r: choose one of %s" % (name, ", ".join(LAW_NAMES)))
    return name


def law_t(name, level):
    """T(level): the law's linearising transform of a (positive) level."""
    if level < TINY:
        level = TINY
    if name == "offset-square":
        return level ** -0.5
    if name == "square-stray":
        return level
    if name == "exponential":
        return math.log(level)
    return 1.0 / level                  # disc, inverse


def law_t_inverse(name, value):
    """The level whose T is value; TINY where the law has run out (beyond its range)."""
    if name == "exponential":
        return math.exp(value)
    if name == "square-stray":
        return value if value > TINY else TINY
    if value <= 0.0:
        return 1.0 / TINY if name != "offset-square" else 1.0 / (TINY * TINY)
    if name == "offset-square":
        return value ** -2
    return 1.0 / value                  # disc, inverse


def law_x(name, distance_cm):
    if name == "square-stray":
        return 1.0 / (distance_cm * distance_cm)
    if name == "disc":
        return distance_cm * distance_cm
    return distance_cm


def fit_law(name, d1_cm, level1, d2_cm, level2):
    """(alpha, beta) with T(level) = alpha + beta * X(d) through both readings."""
    if d1_cm == d2_cm:
        raise ValueError("two different distances are needed to fit a law")
    t1, t2 = law_t(name, level1), law_t(name, level2)
    x1, x2 = law_x(name, d1_cm), law_x(name, d2_cm)
    beta = (t2 - t1) / (x2 - x1)
    return t1 - beta * x1, beta


def law_level(name, alpha, beta, distance_cm):
    return law_t_inverse(name, alpha + beta * law_x(name, distance_cm))


def interpolate(name, d1_cm, level1, d2_cm, level2, distance_cm):
    """The level at distance_cm on the law through both readings."""
    x1, x2 = law_x(name, d1_cm), law_x(name, d2_cm)
    t = (law_x(name, distance_cm) - x1) / (x2 - x1)
    t1 = law_t(name, level1)
    return law_t_inverse(name, t1 + t * (law_t(name, level2) - t1))
