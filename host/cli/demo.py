"""`alex demo`: the rescue mission in the twin, with ALEX's default configuration.

    alex demo [--seed N] [--course maze] [--structure single|per_wheel] [--json FILE]
              [--plot FILE.png] [--firmware ELF]

It prints a line per leg as the robot goes, then a summary: the path, the
simulated time, disconnects, and the victims found (colour and position)
against the scene's truth. --json writes the summary; --plot (needs the
`plot` extra, matplotlib) draws the x-y path over the terrain and the speed
and PWM curves, in the format its extension names (none: PNG), to exactly
that file. Both paths are checked before the mission runs
(host/output_path.py).
"""
import json
import math
import time

from host.cli.link import _whole
from host.output_path import check_output_path, plot_format, save_figure, write_output
from host.sim.courses import COURSE_NAMES


def register(subparsers):
    demo = subparsers.add_parser(
        "demo", help="the rescue mission in the twin (no hardware)",
        description="ALEX drives a route of the seed's setpoints over a hilly maze in the "
                    "twin and reads the colour card at each victim spot.")
    demo.add_argument("--seed", type=_whole(0, 2 ** 31 - 1, "--seed"), default=0,
                      help="draws the route, the cards and the terrain")
    demo.add_argument("--course", default="maze", metavar="NAME|FILE",
                      help="terrain (default maze: hills, bumps under one wheel)")
    demo.add_argument("--structure", choices=("single", "per_wheel"), default=None,
                      help="the brain's loop structure (default ALEX's, per_wheel; single is "
                           "the seed's, which disconnects on bumps under one wheel)")
    demo.add_argument("--json", metavar="FILE", help="write the summary as JSON")
    demo.add_argument("--plot", metavar="FILE.png",
                      help="draw the path over the terrain and the speed/PWM curves")
    from host.cli.twin import add_firmware_option
    add_firmware_option(demo)
    demo.set_defaults(func=_demo)


class Recorder:
    """The plant's truth and the brain's PWMs, once per control tick."""

    def __init__(self):
        self.rows = []

    def __call__(self, twin):
        plant = twin.plant
        self.rows.append((twin.now_ms / 1000.0, plant.x_mm, plant.y_mm,
                          math.degrees((plant.left_slope_rad + plant.right_slope_rad) / 2),
                          plant.v_mm_s, twin.brain.left_pwm, twin.brain.right_pwm))


def _demo(args):
    from host.apps.mission import run_mission
    recorder = Recorder() if args.plot else None
    # Every output is checked before the mission runs (host/output_path.py).
    inputs = [("--course", args.course if args.course not in COURSE_NAMES else None),
              ("--firmware", args.firmware)]
    if args.json:
        check_output_path(args.json, "--json", inputs=inputs, outputs=[("--plot", args.plot)],
                          example="summary.json")
    image_format = None
    if args.plot:
        image_format = plot_format(args.plot, "--plot")
        check_output_path(args.plot, "--plot", inputs=inputs, example="mission.png")
    started = time.perf_counter()
    print("ALEX rescue mission on the twin: course %s, seed %d, %s" % (
        args.course, args.seed, "the firmware %s in simavr" % args.firmware if args.firmware
        else "%s loops" % (args.structure or "per_wheel")))
    summary = run_mission(args.seed, args.course, progress=lambda line: print(line, flush=True),
                          record=recorder, structure=args.structure, firmware=args.firmware)
    wall_s = time.perf_counter() - started
    print()
    _print_summary(summary, wall_s)
    if args.json:
        print("wrote %s" % write_output(args.json, "--json", json.dumps(summary, indent=1) + "\n"))
    if args.plot:
        print("wrote %s" % _plot(recorder.rows, summary, args.plot, image_format))
    return 0


def _print_summary(s, wall_s):
    rows = [("path", " ".join(s["path"])),
            ("simulated time", "%.1f s (%.1f s on this machine)" % (s["sim_seconds"], wall_s)),
            ("disconnects", str(s["disconnects"])),
            ("victims found", "%d of %d" % (s["victims_found_correct"], s["victims_expected"])),
            ("false victims", str(s["false_victims"])),
            ("cards read right", "%d of %d" % (s["cards_read_correct"], s["cards"]))]
    width = max(len(r[0]) for r in rows)
    for name, value in rows:
        print("%-*s  %s" % (width, name, value))
    print()
    print("%-6s %-8s %-8s %-16s %s" % ("leg", "victim", "read", "truth (mm)", "odometry (mm)"))
    for v in s["victims"]:
        print("%-6d %-8s %-8s %-16s %s" % (
            v["leg"], v["color"], v["read"], "(%d, %d)" % tuple(v["position_mm"]),
            "(%d, %d)" % tuple(v["odometry_mm"])))


def _plot(rows, summary, path, image_format):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t, x, y, slope, v, left, right = zip(*rows)
    figure, (ax_path, ax_speed) = plt.subplots(1, 2, figsize=(13, 5.5))
    points = ax_path.scatter(x, y, c=slope, cmap="coolwarm", s=4, vmin=-12, vmax=12)
    figure.colorbar(points, ax=ax_path, label="slope under the robot (deg)")
    for victim in summary["victims"]:
        ok = victim["read"] == victim["color"]
        ax_path.plot(*victim["position_mm"], marker="o" if ok else "x", markersize=10,
                     color=victim["color"], markeredgecolor="k")
    ax_path.set_aspect("equal")
    ax_path.set_xlabel("x (mm)")
    ax_path.set_ylabel("y (mm)")
    ax_path.set_title("path over the terrain (%s, seed %d)" % (summary["course"], summary["seed"]))
    ax_speed.plot(t, v, label="speed (mm/s)", color="k")
    ax_speed.plot(t, left, label="left PWM", alpha=0.7)
    ax_speed.plot(t, right, label="right PWM", alpha=0.7)
    ax_speed.set_xlabel("time (s)")
    ax_speed.legend(loc="upper right")
    ax_speed.set_title("speed and PWM")
    figure.tight_layout()
    try:
        return save_figure(figure, path, "--plot", image_format, dpi=110)
    finally:
        plt.close(figure)
