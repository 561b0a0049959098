"""The plant: ALEX's two PMDC gear motors, the DRV8833-class driver, the
battery, the body on its terrain, and the quantised encoders, stepped at a
fixed dt.

Model (docs/twin.md, "## The plant", has the derivation):
  * Driver, slow decay: each wheel sees d * V_bat with d = pwm / 255 (0 V
    at pwm 0 = braking; with zero_pwm = "coast" pwm 0 opens the bridge and
    the wheel's current is 0). The bridge's on-resistance is in series with
    the winding.
  * Motor at the wheel: I = (d * V_bat - Ke * w) / (R + R_on), T = Kt * I with
    Kt = gear_efficiency * Ke. The inductance is neglected (L/R ~ 0.4 ms for
    a TT motor, well under the ~0.14 s mechanical time constant).
  * Battery: V_bat = V_oc - R_int * (I_quiescent + d_l * I_l + d_r * I_r),
    solved in closed form with this step's duties and last step's speeds.
  * Body: the generalised coordinates are the two wheel speeds w_l, w_r
    (rolling without slip), with the mass matrix from the body's mass and
    yaw inertia and each wheel's own inertia (wheel + rotor * ratio^2).
    Forward force comes from both wheels, yaw torque from their difference
    times half the track.
  * Loads per wheel: the terrain's (m g / 2) sin(slope) * r under that
    wheel, a viscous term, and a set-valued dry friction (gearbox Coulomb +
    stiction, the wheel's rolling resistance and its half of the caster's),
    solved exactly per step as static friction (stuck, |needed| <= static
    limit) or sliding friction, so a wheel at rest stays at exactly 0 until
    its torque beats stiction and nothing creeps or chatters.
  * Integration: semi-implicit Euler; the back-EMF and viscous damping are
    implicit (a constant 2x2 inverse per zero_pwm case), so the step is
    stable for any inertia the parameter ranges allow.

The step is written for CPython speed: constants live in a closure, the state
in plain attributes, and the terrain is cached per millimetre of path.
"""
import math
import random

from host.sim.courses import make_course
from host.sim.params import load_params

PWM_MAX = 255
TERRAIN_CELL_MM = 1.0        # the terrain is sampled once per mm of path (bumps are >= 80 mm)
SIDES = ("left", "right")


def _inverse_2x2(k11, k12, k22):
    det = k11 * k22 - k12 * k12
    return (k22 / det, -k12 / det, k11 / det)


def _try_pattern(rl, rr, k11, k12, k22, s_l, s_r, f_l, f_r, slide_l, slide_r):
    """The speeds if each wheel sticks or slides as given, or None if that
    pattern contradicts itself (a stuck wheel needing more than its static
    limit, or a sliding wheel ending against its friction's direction)."""
    if not slide_l and not slide_r:
        if -s_l <= rl <= s_l and -s_r <= rr <= s_r:
            return 0.0, 0.0, True, True
        return None
    if not slide_l:                          # left sticks, right slides
        for sign in (1.0, -1.0):
            qr = rr - sign * f_r
            ql = -k12 / k11 * qr             # the impulse that keeps u_l at 0
            if -s_l <= ql - rl <= s_l:
                nr = k12 * ql + k22 * qr
                if nr * sign > 0.0:
                    return 0.0, nr, True, False
        return None
    if not slide_r:                          # right sticks, left slides
        for sign in (1.0, -1.0):
            ql = rl - sign * f_l
            qr = -k12 / k22 * ql
            if -s_r <= qr - rr <= s_r:
                nl = k11 * ql + k12 * qr
                if nl * sign > 0.0:
                    return nl, 0.0, False, True
        return None
    for sign_l in (1.0, -1.0):
        ql = rl - sign_l * f_l
        for sign_r in (1.0, -1.0):
            qr = rr - sign_r * f_r
            nl = k11 * ql + k12 * qr
            nr = k12 * ql + k22 * qr
            if nl * sign_l > 0.0 and nr * sign_r > 0.0:
                return nl, nr, False, False
    return None


_PATTERNS = ((False, False), (False, True), (True, False), (True, True))


def _solve_friction(rl, rr, k11, k12, k22, s_l, s_r, f_l, f_r, can_slide_l, can_slide_r):
    """New wheel speeds and stuck flags for u = Kinv (r + p), where p is each
    wheel's dry-friction impulse: |p| <= s (its static limit) with u = 0, or
    p = -f sign(u) while it slides. A wheel that cannot slide (held) sticks.

    With stiction above Coulomb friction more than one pattern can be
    consistent (two wheels breaking away together, or one alone while the
    other is dragged). The first pattern tried is the physical one: a wheel
    slides if its own static limit cannot hold it with both wheels held, so
    equal wheels break away together and the robot goes straight. Then the
    others, sticking preferred."""
    first = (can_slide_l and not -s_l <= rl <= s_l, can_slide_r and not -s_r <= rr <= s_r)
    result = _try_pattern(rl, rr, k11, k12, k22, s_l, s_r, f_l, f_r, *first)
    if result is not None:
        return result
    for slide_l, slide_r in _PATTERNS:
        if (slide_l, slide_r) == first or (slide_l and not can_slide_l) or \
                (slide_r and not can_slide_r):
            continue
        result = _try_pattern(rl, rr, k11, k12, k22, s_l, s_r, f_l, f_r, slide_l, slide_r)
        if result is not None:
            return result
    # Unreachable for a positive-definite K: the Coulomb-only problem always has
    # a solution, and it also meets the stiction limits. Stop rather than guess.
    return 0.0, 0.0, True, True


class Plant:
    """The simulated robot. step(left_pwm, right_pwm) advances dt_s.

    State (plain attributes, read them freely; place() puts the robot at a
    pose and a point along the course):
      time_s, left_ticks, right_ticks (cumulative ints, positive = forward;
      as the Uno's encoder pins count them if [wiring] is not as documented),
      x_mm, y_mm, heading_rad (truth; heading 0 = +x, CCW positive, not wrapped,
      left wheel on the +y side), path_mm (signed distance of the body centre
      along the course), left_speed_rad_s, right_speed_rad_s, v_mm_s,
      omega_rad_s, battery_v, left_current_a, right_current_a,
      left_slope_rad, right_slope_rad (terrain under each wheel).
    """

    def __init__(self, params=None, course=None, seed=0):
        self.params = load_params() if params is None else params
        self.course = make_course("flat", seed) if course is None else course
        self.seed = seed
        self.dt_s = self.params.sim.dt_s
        self.time_s = 0.0
        self.left_ticks = 0
        self.right_ticks = 0
        self.x_mm = 0.0
        self.y_mm = 0.0
        self.heading_rad = 0.0
        self.path_mm = 0.0
        self.left_speed_rad_s = 0.0
        self.right_speed_rad_s = 0.0
        self.v_mm_s = 0.0
        self.omega_rad_s = 0.0
        self.battery_v = self.params.battery.open_circuit_v
        self.left_current_a = 0.0
        self.right_current_a = 0.0
        self.left_held = False
        self.right_held = False
        # A wheel at rest is "stuck": its static friction limit is the stiction.
        self._stuck_l = True
        self._stuck_r = True
        self._steps = 0
        self._rng = random.Random(f"alex-plant:{int(seed)}")
        enc = self.params.encoder
        # Encoder angles in ticks; the count is their floor. A seeded phase
        # within the first tick, so runs do not all start exactly on an edge.
        self._enc_l = self._rng.random() if enc.random_phase else 0.0
        self._enc_r = self._rng.random() if enc.random_phase else 0.0
        self._cells = {}
        self._terrain = None
        self._set_terrain(0.0)
        self.step = self._build_step()
        if not self.params.wiring.as_documented:
            self.step = self._miswired(self.step)

    def step(self, left_pwm, right_pwm):
        """Advance dt_s with these signed PWMs (-255..255, positive drives that
        wheel forward; 0 brakes or coasts per [driver] zero_pwm).

        Each instance replaces this method with the closure _build_step makes
        (its constants in closure cells, which CPython reads faster than
        attributes); this definition is what help(Plant) shows."""
        self.step(left_pwm, right_pwm)

    def place(self, x_mm=0.0, y_mm=0.0, heading_rad=0.0, path_mm=0.0):
        """Put the robot at a pose and a point along the course, at rest."""
        self.x_mm, self.y_mm, self.heading_rad = float(x_mm), float(y_mm), float(heading_rad)
        self.path_mm = float(path_mm)
        self.left_speed_rad_s = self.right_speed_rad_s = 0.0
        self.v_mm_s = self.omega_rad_s = 0.0
        self._stuck_l = self._stuck_r = True
        self._set_terrain(self.path_mm)

    def hold_wheel(self, side, held=True):
        """Fault injection: a held wheel cannot turn (jammed, or gripped by a
        hand); the robot pivots about it. held=False releases it."""
        if side not in SIDES:
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        setattr(self, side + "_held", bool(held))

    # ---- terrain ---------------------------------------------------------

    def _terrain_at(self, path_mm):
        """The cached terrain tuple for the cell holding path_mm:
        (lo_mm, hi_mm, slope_l, slope_r, load_l, load_r, kinetic_l, kinetic_r,
        static_l, static_r, enc_l, enc_r), loads as torques at the wheel
        (N*m) times dt (impulses, as the step uses them), enc_* the encoder
        gain in ticks per (rad/s) per step including slip."""
        course = self.course
        if path_mm >= course.length_mm:
            # Past the course's features the ground is flat: one shared entry.
            entry = self._cells.get("after")
            if entry is None:
                probe_mm = course.length_mm + 1.0
                entry = self._cells["after"] = self._terrain_entry(
                    course.length_mm, math.inf,
                    course.left_slope_rad(probe_mm), course.right_slope_rad(probe_mm))
            return entry
        cell = math.floor(path_mm / TERRAIN_CELL_MM)
        entry = self._cells.get(cell)
        if entry is None:
            centre_mm = (cell + 0.5) * TERRAIN_CELL_MM
            entry = self._cells[cell] = self._terrain_entry(
                cell * TERRAIN_CELL_MM, (cell + 1) * TERRAIN_CELL_MM,
                course.left_slope_rad(centre_mm), course.right_slope_rad(centre_mm))
        return entry

    def _terrain_entry(self, lo_mm, hi_mm, slope_l, slope_r):
        p = self.params
        body, motor, enc = p.body, p.motor, p.encoder
        h = p.sim.dt_s
        r_m = body.wheel_diameter_mm / 2000.0
        weight_n = body.mass_kg * body.gravity_m_s2
        fc = body.caster_load_fraction
        # Rolling resistance on this wheel: its own share of the normal load,
        # plus half the caster's (the caster sits on the centre line).
        roll_per_n = (1.0 - fc) / 2.0 * body.wheel_rolling_coefficient + \
            fc / 2.0 * body.caster_rolling_coefficient
        ticks_per_rad = enc.ticks_per_rev / (2.0 * math.pi)
        out = [lo_mm, hi_mm, slope_l, slope_r]
        loads, kinetic, static, gains = [], [], [], []
        for slope in (slope_l, slope_r):
            # Each wheel lifts half the robot up the slope under it: a bump
            # under one wheel loads that wheel alone.
            loads.append(h * weight_n / 2.0 * math.sin(slope) * r_m)
            roll_n_m = weight_n * math.cos(slope) * roll_per_n * r_m
            kinetic.append(h * (motor.coulomb_n_m + roll_n_m))
            static.append(h * (motor.stiction_n_m + roll_n_m))
            gains.append(h * ticks_per_rad * (1.0 + enc.slip_fraction_per_rad * abs(slope)))
        return tuple(out + loads + kinetic + static + gains)

    def _set_terrain(self, path_mm):
        t = self._terrain = self._terrain_at(path_mm)
        self.left_slope_rad = t[2]
        self.right_slope_rad = t[3]

    # ---- the step --------------------------------------------------------

    def _miswired(self, step):
        """step as the Uno sees a robot wired otherwise than documented ([wiring]):
        its PWMs reach the motors, and the encoders' counts its pins, through
        the wiring. left_ticks and right_ticks are then what the Uno's encoder
        pins count, not the wheels' own counts."""
        wiring = self.params.wiring
        left_motor = -1 if wiring.left_motor_reversed else 1
        right_motor = -1 if wiring.right_motor_reversed else 1
        left_encoder = -1 if wiring.left_encoder_reversed else 1
        right_encoder = -1 if wiring.right_encoder_reversed else 1
        swapped = wiring.encoders_swapped
        plant = self

        def wired_step(left_pwm, right_pwm):
            step(left_motor * left_pwm, right_motor * right_pwm)
            left, right = left_encoder * plant.left_ticks, right_encoder * plant.right_ticks
            plant.left_ticks, plant.right_ticks = (right, left) if swapped else (left, right)
        return wired_step

    def _build_step(self):
        p = self.params
        motor, driver, battery, body, enc = p.motor, p.driver, p.battery, p.body, p.encoder
        h = p.sim.dt_s
        half_h = h / 2.0
        r_m = body.wheel_diameter_mm / 2000.0
        track_m = body.track_mm / 1000.0
        r_total_ohm = motor.resistance_ohm + driver.on_resistance_ohm
        g_s = 1.0 / r_total_ohm                       # winding + bridge conductance
        # Two motors from one batch differ: the right's Ke and Kt are (1 + m/2)
        # times the nominal, the left's (1 - m/2), so their mean stays nominal.
        half_mismatch = motor.mismatch_fraction / 2.0
        ke_l = motor.ke_v_s_per_rad * (1.0 - half_mismatch)
        ke_r = motor.ke_v_s_per_rad * (1.0 + half_mismatch)
        kt_l = motor.kt_n_m_per_a * (1.0 - half_mismatch)
        kt_r = motor.kt_n_m_per_a * (1.0 + half_mismatch)
        ktgh_l = kt_l * g_s * h                       # wheel torque impulse per volt at stall
        ktgh_r = kt_r * g_s * h
        damping_l = kt_l * ke_l * g_s + motor.viscous_n_m_s_per_rad
        damping_r = kt_r * ke_r * g_s + motor.viscous_n_m_s_per_rad
        damping_coast = motor.viscous_n_m_s_per_rad   # open bridge: no back-EMF current
        # Mass matrix in wheel speeds: kinetic energy of the body's translation
        # (m (r/2)^2 on each wheel, shared) and yaw (J (r/track)^2, opposed), plus
        # each wheel's own inertia (wheel + rotor * ratio^2).
        share_m = body.mass_kg * r_m * r_m / 4.0
        share_j = body.yaw_inertia_kg_m2 * (r_m / track_m) ** 2
        wheel_j = body.wheel_inertia_kg_m2 + motor.rotor_inertia_kg_m2 * motor.gear_ratio ** 2
        a = share_m + share_j + wheel_j
        c = share_m - share_j
        k_brake = _inverse_2x2(a + h * damping_l, c, a + h * damping_r)
        # K^-1 for (left coasting, right coasting), indexed 2 * left + right.
        k_cases = (k_brake,
                   _inverse_2x2(a + h * damping_l, c, a + h * damping_coast),
                   _inverse_2x2(a + h * damping_coast, c, a + h * damping_r),
                   _inverse_2x2(a + h * damping_coast, c, a + h * damping_coast))
        coast = driver.zero_pwm == "coast"
        k11b, k12b, k22b = k_brake
        deadband = driver.deadband_pwm
        inv_pwm = 1.0 / PWM_MAX
        rb = battery.internal_resistance_ohm
        voc_q = battery.open_circuit_v - rb * battery.quiescent_current_a
        rb_ke_g_l = rb * ke_l * g_s
        rb_ke_g_r = rb * ke_r * g_s
        rb_g = rb * g_s
        r_half_mm = r_m * 1000.0 / 2.0                # v_mm_s = r_half_mm * (w_l + w_r)
        r_over_track = r_m / track_m                  # omega = r/track * (w_r - w_l)
        noise = enc.noise_ticks_std
        gauss = self._rng.gauss
        floor, cos, sin, inf = math.floor, math.cos, math.sin, math.inf
        solve = _solve_friction
        plant = self

        def step(left_pwm, right_pwm):
            """Advance dt_s with these signed PWMs (-255..255, positive drives
            that wheel forward; see Plant.step)."""
            if not (-PWM_MAX <= left_pwm <= PWM_MAX and -PWM_MAX <= right_pwm <= PWM_MAX):
                raise ValueError(f"PWM must be within -255..255, got {left_pwm}, {right_pwm}")
            dl = 0.0 if -deadband <= left_pwm <= deadband else left_pwm * inv_pwm
            dr = 0.0 if -deadband <= right_pwm <= deadband else right_pwm * inv_pwm
            ul = plant.left_speed_rad_s
            ur = plant.right_speed_rad_s
            vb = (voc_q + rb_ke_g_l * dl * ul + rb_ke_g_r * dr * ur) / \
                (1.0 + rb_g * (dl * dl + dr * dr))
            (lo, hi, _, _, load_l, load_r, kin_l, kin_r, sta_l, sta_r,
             gain_l, gain_r) = plant._terrain
            # Generalised momentum after the drive torque and the terrain's load
            # (impulses over this step); damping is inside K^-1.
            el = ktgh_l * dl * vb - load_l
            er = ktgh_r * dr * vb - load_r
            rl = a * ul + c * ur + el
            rr = c * ul + a * ur + er
            if coast and (left_pwm == 0 or right_pwm == 0):
                k11, k12, k22 = k_cases[2 * (left_pwm == 0) + (right_pwm == 0)]
                el_on = left_pwm != 0
                er_on = right_pwm != 0
            else:
                k11, k12, k22 = k11b, k12b, k22b
                el_on = er_on = True
            held_l = plant.left_held
            held_r = plant.right_held
            stuck_l = plant._stuck_l or held_l
            stuck_r = plant._stuck_r or held_r
            if not (stuck_l or stuck_r):
                # Both sliding last step: try them sliding on (the common case).
                ql = rl - kin_l if ul > 0.0 else rl + kin_l
                qr = rr - kin_r if ur > 0.0 else rr + kin_r
                nl = k11 * ql + k12 * qr
                nr = k12 * ql + k22 * qr
                if nl * ul <= 0.0 or nr * ur <= 0.0:
                    nl, nr, stuck_l, stuck_r = solve(rl, rr, k11, k12, k22, kin_l, kin_r,
                                                     kin_l, kin_r, True, True)
            elif stuck_l and stuck_r and -sta_l <= rl <= sta_l and -sta_r <= rr <= sta_r:
                nl = nr = 0.0                        # at rest, and static friction holds both
            else:
                nl, nr, stuck_l, stuck_r = solve(
                    rl, rr, k11, k12, k22,
                    inf if held_l else (sta_l if stuck_l else kin_l),
                    inf if held_r else (sta_r if stuck_r else kin_r),
                    kin_l, kin_r, not held_l, not held_r)
            plant.left_speed_rad_s = nl
            plant.right_speed_rad_s = nr
            plant._stuck_l = stuck_l
            plant._stuck_r = stuck_r
            # Semi-implicit Euler: the pose moves with the new speeds.
            v_mm_s = r_half_mm * (nl + nr)
            omega = r_over_track * (nr - nl)
            heading = plant.heading_rad
            mid = heading + omega * half_h           # the chord's direction over this step
            plant.heading_rad = heading + omega * h
            ds_mm = v_mm_s * h
            plant.x_mm += ds_mm * cos(mid)
            plant.y_mm += ds_mm * sin(mid)
            path = plant.path_mm + ds_mm
            plant.path_mm = path
            plant.v_mm_s = v_mm_s
            plant.omega_rad_s = omega
            enc_l = plant._enc_l + nl * gain_l
            enc_r = plant._enc_r + nr * gain_r
            plant._enc_l = enc_l
            plant._enc_r = enc_r
            if noise:
                plant.left_ticks = floor(enc_l + gauss(0.0, noise))
                plant.right_ticks = floor(enc_r + gauss(0.0, noise))
            else:
                plant.left_ticks = floor(enc_l)
                plant.right_ticks = floor(enc_r)
            plant.battery_v = vb
            plant.left_current_a = (dl * vb - ke_l * nl) * g_s if el_on else 0.0
            plant.right_current_a = (dr * vb - ke_r * nr) * g_s if er_on else 0.0
            n = plant._steps + 1
            plant._steps = n
            plant.time_s = n * h
            if not lo <= path < hi:
                plant._set_terrain(path)

        return step
