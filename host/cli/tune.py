"""`alex tune ...` and `alex compare`: tuning and the controller matrix on the twin.

    alex tune relay --axis forward|steering [--course flat] [--seed N]
                    [--amplitude PWM|auto] [--structure per_wheel|single] [--json FILE]
    alex tune steps --axis forward|steering [--course flat] [--seed N] [--json FILE]
    alex tune metrics --gains KP,KI,KD --axis forward|steering
                      [--distance MM | --angle DEG] [--plot out.png] [--json FILE]
    alex compare [--courses N] [--seed S] [--jobs J] [--json FILE] [--firmware ELF]

`tune relay` exits 1 when the limit cycle is not readable (a named warning,
no gains), 2 on a usage error. Gains are the brain's: per control tick (10 ms), PWM per tick of error
(host/apps/tune.py's docstring states the conversion from Tab 2-2).
"""
import json
import math
import sys
import time

from shared.drive import config
from shared.errors import AlexError

from host.output_path import check_output_path, plot_format, save_figure, write_output
from host.apps import tune
from host.sim.courses import COURSE_NAMES


def register(subparsers):
    p = subparsers.add_parser("tune", help="relay autotune, the seed's 4-step method, step "
                              "metrics (on the twin)")
    commands = p.add_subparsers(dest="tune_command", metavar="SUBCOMMAND")

    def common(sp):
        sp.add_argument("--axis", required=True, choices=sorted(tune.AXES),
                        help="forward (MOVE) or steering (TURN) controller")
        sp.add_argument("--course", default="flat", choices=COURSE_NAMES,
                        help="the twin's course (default flat)")
        sp.add_argument("--seed", type=int, default=0, help="course and plant seed")
        sp.add_argument("--structure", default="per_wheel", choices=("per_wheel", "single"),
                        help="loop structure (default per_wheel, ALEX's)")
        sp.add_argument("--json", metavar="FILE", help="also write the result as JSON")

    relay = commands.add_parser("relay", help="Astrom-Hagglund relay: Ku, Pu, Tab 2-2 and "
                                "Tyreus-Luyben gains")
    common(relay)
    relay.add_argument("--amplitude", default="auto",
                       help=f"relay amplitude d in PWM (1..{tune.MAX_AMPLITUDE}) or auto "
                       "(default: the smallest that gives a readable limit cycle)")
    relay.set_defaults(func=cmd_relay)

    steps = commands.add_parser("steps", help="the seed's 4-step method (section 2.5.1.3)")
    common(steps)
    steps.set_defaults(func=cmd_steps)

    metrics = commands.add_parser("metrics", help="rise, overshoot, settling, steady-state "
                                  "error of a step")
    common(metrics)
    metrics.add_argument("--gains", required=True, metavar="KP,KI,KD",
                         help="per-tick gains of the axis, e.g. 12,0.25,4")
    size = metrics.add_mutually_exclusive_group()
    size.add_argument("--distance", type=float, metavar="MM",
                      help=f"forward step (default {tune.STEP_DISTANCE_MM} mm)")
    size.add_argument("--angle", type=float, metavar="DEG",
                      help=f"steering step (default {tune.STEP_ANGLE_DEG} deg)")
    metrics.add_argument("--band", type=float, default=tune.SETTLE_BAND_TICKS,
                         metavar="TICKS", help="settling band (default 2 ticks)")
    metrics.add_argument("--plot", metavar="PNG", help="the error curve as a PNG (needs "
                         "the plot extra)")
    metrics.set_defaults(func=cmd_metrics)
    p.set_defaults(func=lambda args: p.print_help(sys.stderr) or 2)

    cp = subparsers.add_parser("compare", help="the controller matrix over seeded courses "
                               "(structure x controller x gains, plus ALEX's default)")
    cp.add_argument("--courses", type=int, default=100, metavar="N",
                    help="courses (default 100: flat, up, down, bumps, maze in turn)")
    cp.add_argument("--seed", type=int, default=0, metavar="S", help="course seed (default 0)")
    cp.add_argument("--jobs", type=int, default=1, metavar="J", help="worker processes")
    cp.add_argument("--speed", type=int, default=200, metavar="MM_S",
                    help="the MOVE's cruise speed (default 200 mm/s)")
    cp.add_argument("--json", metavar="FILE", help="write the matrix as JSON")
    cp.add_argument("--quiet", action="store_true", help="no progress bar")
    from host.cli.twin import add_firmware_option
    add_firmware_option(cp)
    cp.set_defaults(func=cmd_compare)


def _structure(args):
    return config.structure_by_name(args.structure)


def _check_outputs(args):
    """Every output path, checked before the run (host/output_path.py); the
    --plot's image format, or None."""
    firmware = getattr(args, "firmware", None)
    plot = getattr(args, "plot", None)
    inputs = [("--firmware", firmware)]
    if args.json:
        check_output_path(args.json, "--json", inputs=inputs, outputs=[("--plot", plot)],
                          example="result.json")
    if plot:
        image_format = plot_format(plot, "--plot")
        check_output_path(plot, "--plot", inputs=inputs, example="step.png")
        return image_format
    return None


def _write_json(path, data):
    write_output(path, "--json", json.dumps(data, indent=2) + "\n")


def parse_gains(text):
    parts = text.split(",")
    if len(parts) != 3:
        raise AlexError(f"--gains takes three numbers KP,KI,KD, got {text!r}")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise AlexError(f"--gains takes three numbers KP,KI,KD, got {text!r}")
    for name, value in zip(("KP", "KI", "KD"), values):
        if not math.isfinite(value) or value < 0:
            raise AlexError(f"--gains {name} must be a finite number >= 0, got {value:g}")
        if value > 16000:
            raise AlexError(f"--gains {name} = {value:g} is beyond the fixed-point limit")
    return values


def cmd_relay(args):
    _check_outputs(args)
    if args.amplitude == "auto":
        amplitude = None
    else:
        try:
            amplitude = int(args.amplitude)
        except ValueError:
            raise AlexError(f"--amplitude takes a PWM (1..{tune.MAX_AMPLITUDE}) or auto, "
                            f"got {args.amplitude!r}")
    result = tune.relay_test(args.axis, amplitude, _structure(args), args.course, args.seed)
    data = result.to_dict()
    print(f"relay autotune, {args.axis} controller, {args.structure} loops, course "
          f"{args.course} (seed {args.seed})")
    for d, a in result.tried:
        print(f"  auto: d = {d:3d} PWM -> amplitude {_f(a)} ticks")
    print(f"relay d = {result.amplitude_pwm} PWM, hysteresis {result.hysteresis_ticks} tick; "
          f"{result.cycles} cycles analysed")
    print(f"limit cycle: amplitude a = {_f(result.osc_amplitude_ticks)} ticks, "
          f"Pu = {_f(result.pu_ticks)} control ticks ({_f(result.pu_s, 3)} s)")
    print(f"Ku = 4d / (pi sqrt(a^2 - h^2)) = {_f(result.ku, 2)} PWM per tick of error")
    for name, message in result.warnings:
        print(f"warning: {name}: {message}")
    if data["gains"] is None:
        print("no gains: the limit cycle is not readable (see the warnings)")
    else:
        print("gains per control tick (ki = kp / Ti_ticks, kd = kp * Td_ticks; "
              "Tab 2-2: Ki = 2 Kp / Pu, Kd = Kp Pu / 8 with Pu in ticks):")
        print(f"  {'row':7s} {'kp':>9s} {'ki':>9s} {'kd':>9s}")
        for row, g in data["gains"].items():
            print(f"  {row:7s} {g['kp']:9.3f} {g['ki']:9.4f} {g['kd']:9.3f}")
    if args.json:
        _write_json(args.json, data)
    return 0 if result.reliable else 1


def cmd_steps(args):
    _check_outputs(args)
    records = tune.four_step(args.axis, _structure(args), args.course, args.seed)
    print(f"the seed's 4-step method, {args.axis} controller, {args.structure} loops, "
          f"course {args.course} (seed {args.seed}); step: "
          + (f"MOVE {tune.STEP_DISTANCE_MM} mm at {tune.STEP_SPEED_MM_S} mm/s"
             if args.axis == "forward" else
             f"TURN {tune.STEP_ANGLE_DEG} deg at {tune.STEP_SPEED_DEG_S} deg/s"))
    print()
    print(tune.format_step_table(records, args.axis))
    kp, ki, kd = records[-1].pid
    print(f"tuned {args.axis}: kp {kp:g}, ki {ki:g}, kd {kd:g} (per control tick)")
    if args.json:
        _write_json(args.json, {"axis": args.axis, "structure": args.structure,
                                "course": args.course, "seed": args.seed,
                                "steps": [r.to_dict(args.axis) for r in records],
                                "gains": {"kp": kp, "ki": ki, "kd": kd}})
    return 0


def cmd_metrics(args):
    pid = parse_gains(args.gains)
    axis = tune.axis_value(args.axis)
    if args.distance is not None and axis != config.AXIS_FORWARD:
        raise AlexError("--distance is for --axis forward; use --angle for steering")
    if args.angle is not None and axis != config.AXIS_STEERING:
        raise AlexError("--angle is for --axis steering; use --distance for forward")
    if args.distance is not None and not 1 <= abs(args.distance) <= 20000:
        raise AlexError(f"--distance must be 1..20000 mm, got {args.distance:g}")
    if args.angle is not None and not 1 <= abs(args.angle) <= 3600:
        raise AlexError(f"--angle must be 1..3600 deg, got {args.angle:g}")
    if not args.band > 0:
        raise AlexError(f"--band must be > 0 ticks, got {args.band:g}")
    image_format = _check_outputs(args)
    trace = tune.run_step(axis, pid, _structure(args), args.course, args.seed,
                          None if args.distance is None else int(round(args.distance)),
                          None if args.angle is None else int(round(args.angle)))
    m = tune.step_metrics(trace, args.band)
    errors = m.pop("_errors")
    print(f"step metrics, {args.axis} controller kp {pid[0]:g} ki {pid[1]:g} kd {pid[2]:g} "
          f"(per tick), {args.structure} loops, course {args.course}; target "
          f"{m['target_ticks']} ticks")
    print(f"  rise time (10-90 %)   {_f(m['rise_ms'])} ms")
    print(f"  overshoot             {m['overshoot_pct']:.2f} % ({m['overshoot_ticks']:.1f} ticks)")
    print(f"  settling time (+-{args.band:g})  {_f(m['settling_ms'])} ms")
    print(f"  steady-state error    {_f(m['steady_state_error_ticks'])} ticks (worst wheel)")
    print(f"  peak PWM              {m['peak_pwm']}")
    if m["disconnected"]:
        print("  the autopilot DISCONNECTED during the step")
    if args.plot:
        path = plot_errors(trace, errors, args.plot, f"{args.axis} kp {pid[0]:g} ki {pid[1]:g} "
                           f"kd {pid[2]:g}", image_format)
        print(f"wrote {path}")
    if args.json:
        _write_json(args.json, dict(m, axis=args.axis, kp=pid[0], ki=pid[1], kd=pid[2]))
    return 0


def cmd_compare(args):
    from host.apps import compare
    if not 1 <= args.courses <= 10000:
        raise AlexError(f"--courses must be 1..10000, got {args.courses}")
    if not 1 <= args.jobs <= 64:
        raise AlexError(f"--jobs must be 1..64, got {args.jobs}")
    if not 0 <= args.seed < 2 ** 31:
        raise AlexError(f"--seed must be 0..2**31-1, got {args.seed}")
    if not 20 <= args.speed <= 600:
        raise AlexError(f"--speed must be 20..600 mm/s, got {args.speed}")
    _check_outputs(args)
    t0 = time.time()
    if args.firmware:
        from host.sim.avr.uno_sim import check_avr_elf
        from host.apps import compare_firmware
        check_avr_elf(args.firmware)
        result = compare_firmware.run_matrix(args.firmware, args.courses, args.seed, args.jobs,
                                             speed_mm_s=args.speed, progress=not args.quiet)
    else:
        result = compare.run_matrix(args.courses, args.seed, args.jobs, speed_mm_s=args.speed,
                                    progress=not args.quiet)
    elapsed = time.time() - t0
    brain = ("the firmware %s in simavr (per_wheel only: its loops are compiled in)"
             % args.firmware if args.firmware else "the Python brain")
    print(f"alex compare: {args.courses} courses, seed {args.seed}, {brain}, MOVE course length at "
          f"{args.speed} mm/s; tuned gains (4-step, flat): forward "
          f"{_gains_text(result['tuned_gains']['forward'])}, steering "
          f"{_gains_text(result['tuned_gains']['steering'])}")
    print()
    print(compare.format_table(result))
    print()
    print("disconnects per course kind:")
    print(compare.format_per_course(result))
    print(f"\n{elapsed:.1f} s with --jobs {args.jobs}", file=sys.stderr)
    if args.json:
        _write_json(args.json, result)
    return 0


def _gains_text(g):
    return "(" + ", ".join(f"{x:g}" for x in g) + ")"


def plot_errors(trace, errors, out, title, image_format=None):
    """The error curve into out, in image_format (plot_format's: by default,
    what out's extension names), exactly that file; returns out."""
    if image_format is None:
        image_format = plot_format(out, "--plot")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = [x / 1000.0 for x in trace.time_ms]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax1.plot(t, errors, label="target - progress (ticks)")
    ax1.plot(t, [r - (l + rr) / 2.0 for r, l, rr in zip(trace.reference, trace.left,
                                                         trace.right)],
             label="reference - progress (ticks)")
    ax1.axhline(0, color="grey", linewidth=0.5)
    ax1.set_ylabel("error (ticks)")
    ax1.legend()
    ax1.set_title(title)
    ax2.plot(t, trace.left_pwm, label="left PWM")
    ax2.plot(t, trace.right_pwm, label="right PWM")
    ax2.set_ylabel("PWM")
    ax2.set_xlabel("time (s)")
    ax2.legend()
    try:
        return save_figure(fig, out, "--plot", image_format, dpi=100)
    finally:
        plt.close(fig)


def _f(x, digits=1):
    if x is None:
        return "-"
    return f"{x:.{digits}f}"
