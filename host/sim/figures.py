"""Steady-state figures of the plant, in closed form from its parameters:
the breakaway PWM, the stall torque, the terminal speed on a slope.

They say what a parameter file means before anything is simulated (motion
profile limits, a relay's amplitude, docs/twin.md's table), and the tests
hold the plant to them. Both wheels get the same PWM on the same ground, as
the robot driving straight does, and both motors are the nominal one
([motor] mismatch_fraction is ignored).

    python -m host.sim.figures [--params FILE]    prints the table
"""
import argparse
import math

from host.sim.params import load_params

PWM_MAX = 255
TABLE_PWMS = (0, 60, 100, 160, 255)


class _Terms:
    """The plant's constants, as plant.py builds them."""

    def __init__(self, params):
        m, d, bat, body = params.motor, params.driver, params.battery, params.body
        self.g_s = 1.0 / (m.resistance_ohm + d.on_resistance_ohm)
        self.kt = m.kt_n_m_per_a
        self.ke = m.ke_v_s_per_rad
        self.visc = m.viscous_n_m_s_per_rad
        self.rb = bat.internal_resistance_ohm
        self.voc_q = bat.open_circuit_v - self.rb * bat.quiescent_current_a
        self.r_m = body.wheel_diameter_mm / 2000.0
        self.weight_n = body.mass_kg * body.gravity_m_s2
        fc = body.caster_load_fraction
        self.roll_per_n = (1 - fc) / 2 * body.wheel_rolling_coefficient + \
            fc / 2 * body.caster_rolling_coefficient
        self.coulomb = m.coulomb_n_m
        self.stiction = m.stiction_n_m
        self.deadband = d.deadband_pwm

    def duty(self, pwm):
        return 0.0 if abs(pwm) <= self.deadband else pwm / PWM_MAX

    def wheel_load_n_m(self, slope_rad):
        """Terrain load and rolling resistance on one wheel."""
        return (self.weight_n / 2 * math.sin(slope_rad) * self.r_m,
                self.weight_n * math.cos(slope_rad) * self.roll_per_n * self.r_m)


def stall_torque_n_m(params, pwm):
    """One wheel's motor torque at rest, both wheels at pwm (battery sagging
    under both stall currents)."""
    t = _Terms(params)
    d = t.duty(pwm)
    volts = t.voc_q / (1.0 + 2.0 * t.rb * t.g_s * d * d)
    return t.kt * t.g_s * d * volts


def breakaway_pwm(params, slope_deg=0.0):
    """The smallest PWM that starts the robot from rest up slope_deg (0: flat),
    or None if even 255 cannot."""
    t = _Terms(params)
    load, roll = t.wheel_load_n_m(math.radians(slope_deg))
    for pwm in range(PWM_MAX + 1):
        if stall_torque_n_m(params, pwm) > t.stiction + roll + load:
            return pwm
    return None


def terminal_speed_rad_s(params, pwm, slope_deg=0.0):
    """Each wheel's steady speed at pwm >= 0 up slope_deg (negative: down):
    0.0 if the robot stays put, negative if the slope rolls it back. Linear in
    the speed w: the battery gives V = (V_q + R_b Ke g 2 d w) / (1 + 2 R_b g d^2),
    and Kt g (d V - Ke w) = load + viscous w + (coulomb + rolling) sign(w)."""
    if pwm < 0:
        raise ValueError("terminal_speed_rad_s takes pwm >= 0 (the plant is symmetric)")
    t = _Terms(params)
    d = t.duty(pwm)
    load, roll = t.wheel_load_n_m(math.radians(slope_deg))
    net = stall_torque_n_m(params, pwm) - load       # what friction has to hold at rest
    if abs(net) <= t.stiction + roll:
        return 0.0
    den = 1.0 + 2.0 * t.rb * t.g_s * d * d
    alpha, beta = t.voc_q / den, 2.0 * t.rb * t.ke * t.g_s * d / den
    resist = load + math.copysign(t.coulomb + roll, net)
    return (t.kt * t.g_s * d * alpha - resist) / \
        (t.kt * t.g_s * t.ke + t.visc - t.kt * t.g_s * d * beta)


def no_load_speed_rad_s(params):
    """The ideal no-load speed at the battery's open-circuit voltage: V / Ke."""
    return params.battery.open_circuit_v / params.motor.ke_v_s_per_rad


def table(params):
    """Lines of text: what the robot does at a few PWMs and slopes."""
    r_mm = params.body.wheel_diameter_mm / 2
    rpm = 60 / (2 * math.pi)
    lines = [
        f"Kt at the wheel            {params.motor.kt_n_m_per_a:.3f} N*m/A "
        f"(gear_efficiency * Ke)",
        f"ideal no-load speed        {no_load_speed_rad_s(params) * rpm:.0f} rpm "
        f"at {params.battery.open_circuit_v:g} V",
        f"stall torque at PWM 255    {stall_torque_n_m(params, 255):.3f} N*m per wheel",
        "",
        "slope_deg  breakaway_pwm  " + "  ".join(f"{'v@%d mm/s' % p:>10s}" for p in TABLE_PWMS),
    ]
    for slope in (0.0, 5.0, 10.0, 15.0, -10.0):
        start = breakaway_pwm(params, slope)
        speeds = "  ".join(f"{terminal_speed_rad_s(params, p, slope) * r_mm:10.0f}"
                           for p in TABLE_PWMS)
        lines.append(f"{slope:9.0f}  {str(start):>13s}  {speeds}")
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m host.sim.figures", description=__doc__)
    parser.add_argument("--params", metavar="FILE", help="a twin parameter TOML file")
    args = parser.parse_args(argv)
    print("\n".join(table(load_params(args.params))))


if __name__ == "__main__":
    main()
