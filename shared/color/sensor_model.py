"""A physical model of what the TCS3200 sees: for the desktop twin, the sim HAL
back-end and the accuracy benchmark.

Reflected light falls off with distance, and the sensor's output frequency is
proportional to the irradiance on its photodiodes:

    f(d) = gain * law(d) + stray * white_hz + ambient     (per colour, per channel)

law(d) is one of the distance laws of shared/color/laws.py, fitted so it
passes exactly through both columns of the seed's Tab 4.1 (2 cm and 8 cm).
The default, "offset-square", is A / (d + d0)^2: the LED and the card are not
point sources and the lens is not at the card, so the inverse square is
softened. It is linear in irradiance, not in period: a period halfway between
the two columns is not the reading at 5 cm. The others (an inverse square
with a constant part, a disc source, 1/d, an exponential) go through the same
two columns and differ in between: the family the classifier must hold on.

Parameters the benchmark varies:
    law         the distance law (SensorModel(law=...))
    gain        LED brightness / illumination relative to the seed's lab (1.0)
    stray       light that reaches the sensor without the card's colour, as a
                fraction of the white card's level at 2 cm on each channel
                (the issue's "up to 5 %"); it does not scale with gain
    ambient_hz  the same in absolute Hz (per channel with a tuple)
    noise       relative (1-sigma) noise per channel per reading
Edge jitter is a time-domain effect and lives in the sim HAL back-end.

The clear channel is not in Tab 4.1; it is modelled as the sum of R, G and B
(its photodiodes have no filter). Frequencies are at 20 % scaling, Tab 4.1's,
and scale linearly with the S0/S1 setting.
"""
from shared.color.laws import DEFAULT_LAW, check_law, fit_law, law_level
from shared.color.table41 import (COLORS, FAR_CM, NEAR_CM, TAB41_PERIODS_US,
                                  TABLE_SCALING_PERCENT)

from shared.color.features import US_PER_S
FULL_SCALE_HZ_AT_100 = 600000    # TCS3200 datasheet: typ. full-scale output
DARK_HZ_AT_100 = 2.0             # datasheet: typ. dark frequency
CHANNEL_NAMES = ("r", "g", "b", "clear")


def fit_inverse_square(near_hz, far_hz, near_cm=NEAR_CM, far_cm=FAR_CM):
    """(A, d0) with A / (d + d0)^2 through both points; near must be brighter."""
    if not near_hz > far_hz > 0:
        raise ValueError("the near reading must be brighter than the far one")
    k = (near_hz / far_hz) ** 0.5          # (far + d0) / (near + d0)
    d0_cm = (far_cm - k * near_cm) / (k - 1.0)
    if d0_cm <= -near_cm:
        raise ValueError("these readings fall off faster than 1/d^2 allows")
    return near_hz * (near_cm + d0_cm) ** 2, d0_cm


class SensorModel:
    """f(colour, channel, distance) fitted to a periods table like Tab 4.1,
    under one distance law."""

    def __init__(self, periods_table_us=None, law=DEFAULT_LAW):
        table = periods_table_us or TAB41_PERIODS_US
        self.law = check_law(law)
        self.colors = tuple(c for c in COLORS if c in table) + tuple(
            c for c in table if c not in COLORS)
        self._curves = {}
        for color in self.colors:
            far_us, near_us = table[color]
            self._curves[color] = tuple(
                fit_law(law, NEAR_CM, US_PER_S / near_us[i], FAR_CM, US_PER_S / far_us[i])
                for i in range(3))
        white = table.get("white") or min(table.values(), key=lambda row: sum(row[1]))
        self.white_hz = tuple(US_PER_S / white[1][i] for i in range(3))

    def curve(self, color, channel_index):
        """(alpha, beta) of the law's fit: T(f) = alpha + beta * X(d) (laws.py)."""
        return self._curves[color][channel_index]

    def reflected_hz(self, color, distance_cm, gain=1.0):
        """Noise-free (r, g, b) at 20 % scaling, without ambient light."""
        if color not in self._curves:
            raise ValueError("the sensor model knows no colour %r (it knows %s)"
                             % (color, ", ".join(self.colors)))
        if not distance_cm > 0:
            raise ValueError("a distance must be > 0 cm, not %r" % (distance_cm,))
        out = []
        for alpha, beta in self._curves[color]:
            out.append(gain * law_level(self.law, alpha, beta, distance_cm))
        return out

    def channels_hz(self, color, distance_cm, gain=1.0, ambient_hz=0.0,
                    scaling_percent=TABLE_SCALING_PERCENT, noise=0.0, rng=None,
                    uniform_noise=False, stray=0.0):
        """(r, g, b, clear) output frequencies, with noise drawn from rng:
        Gaussian with sigma `noise`, or uniform within +-noise if uniform_noise.
        stray: a fraction of the white card's 2 cm level added to each channel.

        color None is the covered sensor (nothing reflected): the dark reading.
        """
        if color is None:
            rgb = [0.0, 0.0, 0.0]
        else:
            rgb = self.reflected_hz(color, distance_cm, gain)
        if stray:
            rgb = [rgb[i] + stray * self.white_hz[i] for i in range(3)]
        rgbc = [rgb[0], rgb[1], rgb[2], rgb[0] + rgb[1] + rgb[2]]
        scale = scaling_percent / TABLE_SCALING_PERCENT
        dark_hz = DARK_HZ_AT_100 * scaling_percent / 100
        full_scale_hz = FULL_SCALE_HZ_AT_100 * scaling_percent / 100
        out = []
        for i in range(4):
            ambient = ambient_hz[i] if isinstance(ambient_hz, (tuple, list)) else ambient_hz
            value = (rgbc[i] + ambient) * scale
            if noise and rng is not None:
                value *= 1.0 + (rng.uniform(-noise, noise) if uniform_noise else rng.gauss(0.0, noise))
            value += dark_hz
            if value < dark_hz:
                value = dark_hz
            if value > full_scale_hz:
                value = full_scale_hz
            out.append(value)
        return tuple(out)
