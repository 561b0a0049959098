"""Kinematics under the real micropython binary: the brain's integer geometry
(shared/drive/geometry.py, the firmware's reference) gives the same integers
as CPython, the float kinematics the same values to double precision."""
import json

from conftest import run_micropython
from shared.drive.geometry import DriveFactors
from shared.kinematics import DriveGeometry, Odometry, SetpointPlans, SETPOINT_NAMES

GEOMETRIES = [(65.0, 150.0, 192), (42.0, 98.5, 20), (80.0, 230.0, 1440), (33.3, 120.0, 4096)]
VALUES = [0, 1, -1, 7, -7, 100, -250, 999, 12345, -32767, 32767]

SCRIPT = r"""
import json
from shared.drive.geometry import DriveFactors
from shared.kinematics import DriveGeometry, Odometry, SetpointPlans, SETPOINT_NAMES
out = []
for d, t, n in %s:
    g = DriveGeometry(d, t, n)
    f = DriveFactors(int(d * 1000), int(t * 1000), n, 600, 720)
    ints = [[f.mm_to_ticks(v), f.turn_deg_to_ticks(v), f.move_speed_q10(v), f.turn_speed_q10(v)]
            for v in %s] + [[f.move_accel_q10, f.turn_accel_q10] + list(f.um_per_tick)
                            + list(f.mdeg_per_diff)]
    plans = SetpointPlans(g, 300.0)
    odo = Odometry(g)
    for k in range(200):
        odo.update((k * 7) %% 23 - 5, (k * 11) %% 19 - 3)
    out.append([ints, [list(plans.plan_ticks(s)) for s in SETPOINT_NAMES],
                [odo.x_mm, odo.y_mm, odo.theta_rad], list(g.inverse(123.0, 0.7))])
print("RESULT " + json.dumps(out))
""" % (json.dumps(GEOMETRIES), json.dumps(VALUES))


def cpython_results():
    out = []
    for d, t, n in GEOMETRIES:
        g = DriveGeometry(d, t, n)
        f = DriveFactors(int(d * 1000), int(t * 1000), n, 600, 720)
        ints = [[f.mm_to_ticks(v), f.turn_deg_to_ticks(v), f.move_speed_q10(v),
                 f.turn_speed_q10(v)] for v in VALUES] + [
            [f.move_accel_q10, f.turn_accel_q10] + list(f.um_per_tick) + list(f.mdeg_per_diff)]
        plans = SetpointPlans(g, 300.0)
        odo = Odometry(g)
        for k in range(200):
            odo.update((k * 7) % 23 - 5, (k * 11) % 19 - 3)
        out.append([ints, [list(plans.plan_ticks(s)) for s in SETPOINT_NAMES],
                    [odo.x_mm, odo.y_mm, odo.theta_rad], list(g.inverse(123.0, 0.7))])
    return out


def test_micropython_kinematics_match_cpython(micropython):
    result = run_micropython(micropython, SCRIPT)
    assert result.returncode == 0, result.stdout + result.stderr
    line = [l for l in result.stdout.splitlines() if l.startswith("RESULT ")][0]
    theirs = json.loads(line[len("RESULT "):])
    ours = cpython_results()
    for (their_ints, their_plans, their_pose, their_wheels), (
            our_ints, our_plans, our_pose, our_wheels) in zip(theirs, ours):
        assert their_ints == our_ints and their_plans == our_plans
        for a, b in zip(their_pose + their_wheels, our_pose + our_wheels):
            assert abs(a - b) <= 1e-9 * (1 + abs(b))
    assert len(theirs) == len(GEOMETRIES)
