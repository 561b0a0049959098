"""`alex color ...`: classify readings, calibrate the sensor, learn colours, read it.

    alex color classify [--classifier default|seed|seed-rules] [--calibration FILE] [--units us|hz]
        JSON lines in, {"r": 252, "g": 399, "b": 258} (periods in µs as Tab 4.1, or
        --units hz), or {"readings": [{"r": .., "g": .., "b": ..}, ...]}: several
        readings of one card at one pose, classified together by their joint
        likelihood. One {"color", "confidence", "memberships"} line out per line.
    alex color calibrate [--hal sim] [--output FILE]
        walks through the dark and white references and writes them, dated.
    alex color learn NAME [--calibration FILE] [--distances 2,5,8] [--samples N]
        records the card NAME at each distance into the calibration file.
    alex color read [--count N] [--samples N] [--calibration FILE]
        reads the sensor and prints classified results as JSON lines, each
        fusing N readings of the card (default 2).

Which calibration the sensor commands (read, learn, the console's `color`,
python -m device.run) use is one rule, device.calibration.sensor_calibration
and docs/color.md "Which calibration"; classify uses one only when given.

On the sim back-end (--hal sim), calibrate and learn put the card they ask
for in front of the simulated sensor, so they run without hardware.
"""
import json
import math
import sys

from shared.color import CLASSIFIER_NAMES, make_classifier
from shared.color.features import reexpress, tab41_references
from shared.color.laws import DEFAULT_LAW, LAW_NAMES
from shared.color.result import UNKNOWN, result_to_dict
from shared.errors import AlexError, ConfigError

from device.color_service import DEFAULT_READINGS_PER_RESULT
from host import stdin_text

DEFAULT_DISTANCES_CM = "2,5,8"
# Readings per reference or learnt card: the median of 20 full readings
# (~0.4 s) has about a fifth of one reading's noise.
DEFAULT_REFERENCE_SAMPLES = 20
MAX_SAMPLES = 50
MAX_READINGS_PER_LINE = 64


def register(subparsers):
    color = subparsers.add_parser("color", help="TCS3200 colour sensing: classify, calibrate, learn, read")
    commands = color.add_subparsers(dest="color_command", metavar="SUBCOMMAND")
    color.set_defaults(func=lambda args: _usage(color))

    classify = commands.add_parser("classify", help="classify JSON-line readings from stdin")
    classify.add_argument("--classifier", choices=CLASSIFIER_NAMES, default="default",
                          help="default: calibrated fuzzy sets; seed: Tab 4.1 triangles; "
                               "seed-rules: Tab 4.2 LOW/MED/HIGH rules")
    classify.add_argument("--calibration", metavar="FILE",
                          help="the readings were taken under this calibration (alex color calibrate)")
    classify.add_argument("--units", choices=("us", "hz"), default="us",
                          help="r, g, b are periods in µs (Tab 4.1's unit, the default) or frequencies in Hz")
    classify.set_defaults(func=cmd_classify)

    for name, helptext, func in (
            ("calibrate", "record the dark and white references", cmd_calibrate),
            ("learn", "record a colour card into the calibration table", cmd_learn),
            ("read", "read and classify the sensor", cmd_read)):
        sub = commands.add_parser(name, help=helptext)
        if name == "learn":
            sub.add_argument("name", metavar="NAME", help="the colour's name, e.g. red")
        sub.add_argument("--hal", help="HAL back-end: lgpio, rpigpio, machine or sim "
                                       "(default: $ALEX_HAL, else lgpio)")
        sub.add_argument("--pins", help="s0,s1,s2,s3,out BCM numbers (default 17,27,22,23,24)")
        if name == "read":
            sub.add_argument("--samples", "--average", type=int, default=DEFAULT_READINGS_PER_RESULT,
                             metavar="N", help="readings of the card fused into each result by "
                             "their joint likelihood (default %d, 1..%d; --average is the old name)"
                             % (DEFAULT_READINGS_PER_RESULT, MAX_SAMPLES))
        else:
            sub.add_argument("--samples", type=int, default=DEFAULT_REFERENCE_SAMPLES, metavar="N",
                             help="readings per reference or card, their median (default %d)"
                             % DEFAULT_REFERENCE_SAMPLES)
        if name == "calibrate":
            sub.add_argument("--output", metavar="FILE", help="where to write (default: "
                             "$ALEX_COLOR_CALIBRATION or ~/.config/alex/color_calibration.toml)")
        else:
            sub.add_argument("--calibration", metavar="FILE", help="calibration file to use")
        if name == "learn":
            sub.add_argument("--distances", default=DEFAULT_DISTANCES_CM,
                             help="distances in cm to record at (default %s)" % DEFAULT_DISTANCES_CM)
        if name == "read":
            sub.add_argument("--count", type=int, default=1, help="results to print (default 1)")
            sub.add_argument("--classifier", choices=CLASSIFIER_NAMES, default="default")
        sub.add_argument("--sim-color", default="red",
                         help="sim only: the card in front of the simulated sensor (default red; "
                              "calibrate and learn choose their own)")
        sub.add_argument("--sim-distance-cm", type=float, default=4.0,
                         help="sim only: the card's distance in cm (default 4)")
        sub.add_argument("--sim-gain", type=float, default=1.0,
                         help="sim only: illumination gain of the simulated scene")
        sub.add_argument("--sim-noise", type=float, default=0.0,
                         help="sim only: relative noise per channel")
        sub.add_argument("--sim-stray", type=float, default=0.0,
                         help="sim only: stray light, a fraction of the white card's 2 cm level")
        sub.add_argument("--sim-law", choices=LAW_NAMES, default=DEFAULT_LAW,
                         help="sim only: the distance law of the simulated sensor")
        sub.set_defaults(func=func)


def _usage(parser):
    parser.print_help(sys.stderr)
    return 2


# --- classify --------------------------------------------------------------

def parse_line(line, line_number, units):
    """[(r, g, b) Hz]: the one reading of a line, or its "readings"."""
    try:
        data = json.loads(line)
    except RecursionError:
        raise AlexError("line %d: nested too deeply to be a reading: expected "
                        "{\"r\": 252, \"g\": 399, \"b\": 258}" % line_number)
    except ValueError as error:
        raise AlexError("line %d: not JSON (%s): expected {\"r\": 252, \"g\": 399, \"b\": 258} "
                        "or {\"readings\": [{\"r\": ...}, ...]}" % (line_number, error))
    if not isinstance(data, dict):
        raise AlexError("line %d: expected a JSON object with r, g and b (or readings), got %s"
                        % (line_number, _json_type(data)))
    if "readings" not in data:
        return [parse_reading(data, "line %d" % line_number, units)]
    readings = data["readings"]
    if any(key in data for key in ("r", "g", "b")):
        raise AlexError("line %d: give either r, g and b or \"readings\", not both" % line_number)
    if not isinstance(readings, list) or not readings:
        raise AlexError("line %d: \"readings\" must be a non-empty list of {\"r\", \"g\", \"b\"} "
                        "objects, got %s" % (line_number, _shown(readings)))
    if len(readings) > MAX_READINGS_PER_LINE:
        raise AlexError("line %d: %d readings on one line; at most %d are fused"
                        % (line_number, len(readings), MAX_READINGS_PER_LINE))
    out = []
    for index, reading in enumerate(readings, 1):
        where = "line %d, reading %d" % (line_number, index)
        if not isinstance(reading, dict):
            raise AlexError("%s: expected a JSON object with r, g and b, got %s"
                            % (where, _json_type(reading)))
        out.append(parse_reading(reading, where, units))
    return out


def _json_type(value):
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return "a string"
    if value is None:
        return "null"
    return "a " + type(value).__name__


def _shown(value):
    shown = json.dumps(value)
    if len(shown) > 40:       # a 400-digit number is not worth echoing whole
        shown = shown[:20] + "..." + shown[-8:] + " (%d characters)" % len(shown)
    return shown


def parse_reading(data, where, units):
    """(r, g, b) Hz of one {"r", "g", "b"} object; where: "line 3" or the like."""
    values = []
    unit = "µs" if units == "us" else "Hz"
    for key in ("r", "g", "b"):
        if key not in data:
            raise AlexError("%s: no \"%s\" key: each reading needs r, g and b (%s)"
                            % (where, key, unit))
        value = data[key]
        number = _finite_float(value)
        if number is None or number <= 0:
            raise AlexError("%s: \"%s\" must be a positive finite number of %s, got %s"
                            % (where, key, unit, _shown(value)))
        values.append(number)
    if units == "us":
        hz = tuple(1e6 / v for v in values)
        for key, value, frequency in zip("rgb", values, hz):
            if not math.isfinite(frequency):
                raise AlexError("%s: \"%s\" = %g µs is too short a period: its frequency "
                                "is beyond any float; a TCS3200 period is some µs"
                                % (where, key, value))
        return hz
    return tuple(values)


def _finite_float(value):
    """float(value) for a finite JSON number, else None: JSON integers are
    unbounded, and one too big for a float is as bad a reading as 1e999."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if math.isfinite(number) else None


def build_classifier(name, calibration_path):
    """(classifier, function mapping a reading in Hz to what the classifier takes)."""
    if not calibration_path:
        return make_classifier(name), lambda hz: hz
    from device.calibration import load_calibration
    calibration = load_calibration(calibration_path)
    if name == "default":
        return calibration.classifier("default"), lambda hz: hz
    # The seed's triangles live in the seed lab's units: carry a calibrated
    # reading over to Tab 4.1's references first.
    references, seed_references = calibration.references(), tab41_references()
    return make_classifier(name), lambda hz: reexpress(hz, references, seed_references)


def cmd_classify(args):
    classifier, convert = build_classifier(args.classifier, args.calibration)
    out = sys.stdout
    for line_number, line in stdin_text.lines():
        if not line.strip():
            continue
        readings = [convert(hz) for hz in parse_line(line, line_number, args.units)]
        result = classifier.classify_readings_hz(readings)
        out.write(json.dumps(result_to_dict(result)) + "\n")
        out.flush()
    return 0


# --- the sensor commands ---------------------------------------------------

def _check_sim_scene(args, scene_color):
    """On the sim back-end the scene must be one the sensor model can show:
    checked before any pin is claimed, so a typo costs nothing."""
    from device.hal import backend_name
    from shared.color.sensor_model import SensorModel
    if backend_name(args.hal) != "sim":
        return
    known = SensorModel().colors
    color = scene_color or args.sim_color
    if color not in known:
        option = "the colour name" if scene_color else "--sim-color"
        raise AlexError("the sim back-end can only show the cards of its sensor model (%s): "
                        "%s %r is not one of them" % (", ".join(known), option, color))
    for option, value, low, high in (("--sim-distance-cm", args.sim_distance_cm, 0.5, 50.0),
                                     ("--sim-gain", args.sim_gain, 0.01, 100.0),
                                     ("--sim-noise", args.sim_noise, 0.0, 0.5),
                                     ("--sim-stray", args.sim_stray, 0.0, 1.0)):
        if not (math.isfinite(value) and low <= value <= high):
            raise AlexError("%s must be between %g and %g, not %g" % (option, low, high, value))


def _open(args, scene_color=None):
    from device.hal.sim_tcs3200 import SimScene
    from device.sensor_setup import open_sensor
    _check_sim_scene(args, scene_color)
    scene = SimScene(scene_color or args.sim_color, args.sim_distance_cm, args.sim_gain,
                     noise=args.sim_noise, stray=args.sim_stray, law=args.sim_law)
    hal_options = {"edge_jitter_us": 2.0, "seed": 1} if (args.hal or "").lower() == "sim" else None
    return open_sensor(args.hal, args.pins, scene, hal_options=hal_options)


def _ask(prompt, step):
    print(prompt + " [Enter to read, q to quit] ", end="", flush=True)
    answer = stdin_text.readline("the answer at the %s step" % step)
    print()
    if not answer:
        raise AlexError("calibration stopped: no answer at the %s step (end of input)" % step)
    if answer.strip().lower() in ("q", "quit"):
        raise AlexError("stopped at the %s step; nothing was written" % step)


def _check_samples(args):
    if not 1 <= args.samples <= MAX_SAMPLES:
        raise AlexError("--samples must be 1..%d, not %d" % (MAX_SAMPLES, args.samples))


def _measure(sensor, samples):
    from device.calibration import measure_reference
    return measure_reference(sensor, samples)


def _show(label, hz):
    def one(channel, frequency_hz):
        if frequency_hz <= 0:
            return "%s no edges (0 Hz)" % channel
        return "%s %.0f Hz (%.1f µs)" % (channel, frequency_hz, 1e6 / frequency_hz)
    print("  %s: " % label + "  ".join(one(c, f) for c, f in zip(("R", "G", "B", "clear"), hz)))


def cmd_calibrate(args):
    from device.calibration import (Calibration, _make_parent_dirs, backup_calibration,
                                    check_target, default_path, load_calibration,
                                    save_calibration)
    from host.file_lock import FileLock
    path = args.output or default_path()
    _check_samples(args)
    check_target(path)              # before any prompt: a bad --output costs nothing
    hal, sensor, sim = _open(args)
    try:
        dark, white = _calibration_steps(args, sensor, sim, hal.name)
    finally:
        hal.close()
    try:
        calibration = Calibration(dark, white, scaling_percent=sensor.scaling_percent,
                                  white_distance_cm=2.0)
    except ValueError as error:
        raise AlexError("calibration not saved: %s" % error)
    # The old file's learnt colours are kept, carried over to the new references.
    # The old file itself is kept as .bak: a recalibration is never a loss.
    # Under the lock, so a `learn` writing meanwhile is not lost either.
    _make_parent_dirs(path)
    with FileLock(path, what="calibration file"):
        exists = _exists(path)
        kept, unreadable = 0, None
        if exists:
            try:
                kept = calibration.adopt_learnt(load_calibration(path))
            except ConfigError as error:
                unreadable = error
        backup = backup_calibration(path) if exists else None
        save_calibration(calibration, path)
    print("Saved to %s (%s)." % (path, calibration.date))
    if kept:
        print("Kept the old file's %d learnt colour(s) (%s), carried over to the new references."
              % (kept, ", ".join(sorted(calibration.learnt))))
    if unreadable:
        print("The old file could not be read, so no learnt colours were kept from it (%s)."
              % unreadable)
    if backup:
        print("The previous file is kept as %s." % backup)
    return 0


def _exists(path):
    import os
    return os.path.exists(path)


def _calibration_steps(args, sensor, sim, hal_name):
    from device.tcs3200 import SensorTimeout
    print("TCS3200 calibration (%s back-end, %d %% scaling), %d readings per step."
          % (hal_name, sensor.scaling_percent, args.samples))
    _ask("1/2 Dark: cover the sensor (LEDs' light must not come back: press a black card "
         "against it).", "dark")
    if sim:
        sim.scene.color = None
        sim.refresh()
    try:
        dark = _measure(sensor, args.samples)
    except SensorTimeout:
        # Fully dark, the TCS3200 may give no edge at all: that is a dark reading of ~0 Hz.
        dark = (0.0, 0.0, 0.0, 0.0)
    _show("dark", dark)
    _ask("2/2 White: hold a white card 2 cm in front of the sensor.", "white")
    if sim:
        sim.scene.color, sim.scene.distance_cm = "white", 2.0
        sim.refresh()
    white = _measure(sensor, args.samples)
    _show("white", white)
    return dark, white


def _distances(text):
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        values = []
    if not values or any(not 0 < v <= 50 for v in values):
        raise AlexError("--distances must be a comma-separated list of cm, such as 2,5,8, not %r" % text)
    return values


def cmd_learn(args):
    from device.calibration import load_calibration, save_calibration
    from device import tomlite
    from host.file_lock import FileLock
    name = args.name.strip().lower()
    if not name or name == UNKNOWN or any(c not in tomlite.BARE_KEY_CHARS for c in name):
        raise AlexError("a colour name is letters, digits, _ or - (and not 'unknown'), not %r" % args.name)
    distances = _distances(args.distances)
    _check_samples(args)
    measured_under = load_calibration(args.calibration)   # refuse a bad file before any prompt
    hal, sensor, sim = _open(args, scene_color=name)
    readings = []
    try:
        for distance_cm in distances:
            _ask("Hold the %s card %g cm in front of the sensor." % (name, distance_cm),
                 "%g cm" % distance_cm)
            if sim:
                sim.scene.distance_cm = distance_cm
                sim.refresh()
            hz = _measure(sensor, args.samples)
            _show("%s at %g cm" % (name, distance_cm), hz)
            readings.append((hz[:3], distance_cm))
    finally:
        hal.close()
    # Another `alex color learn` (or calibrate) may have written the file while
    # the cards were held up: merge into what is there now, under the lock.
    with FileLock(measured_under.path, what="calibration file"):
        calibration = load_calibration(measured_under.path)
        before = len(calibration.learnt.get(name, []))
        same_refs = (calibration.dark_hz == measured_under.dark_hz and
                     calibration.white_hz == measured_under.white_hz)
        for hz_rgb, distance_cm in readings:
            if not same_refs:   # recalibrated meanwhile: carry the reading over, as calibrate does
                hz_rgb = reexpress(hz_rgb, measured_under.references(), calibration.references())
            calibration.learn(name, hz_rgb, distance_cm)
        path = save_calibration(calibration, option_hint="--calibration FILE")
    print("Learnt %s: %d reading(s) added (%d in all) to %s." % (
        name, len(distances), before + len(distances), path))
    print(_law_report(calibration))
    return 0


def _law_report(calibration):
    """Which distance laws the learnt cards follow (shared/color/laws.py)."""
    from shared.color.default_classifier import law_weights
    table = calibration.color_table()
    samples = dict((name, table.samples(name)) for name in table.colors())
    weights = sorted(law_weights(samples, table.references), key=lambda lw: -lw[1])
    if len(weights) == len(LAW_NAMES) and max(w for _, w in weights) - min(w for _, w in weights) < 1e-9:
        return ("Distance law: not told yet (learn cards at three distances or more, "
                "such as --distances 2,5,8).")
    return "Distance law your cards follow: " + ", ".join(
        "%s %.2f" % (law, weight) for law, weight in weights if weight >= 0.01) + "."


def cmd_read(args):
    from device.calibration import sensor_calibration
    from device.color_service import ColorService, result_to_dict as service_dict
    import asyncio
    if args.count < 1:
        raise AlexError("--count must be at least 1")
    _check_samples(args)
    calibration = sensor_calibration(args.calibration)
    classifier = calibration.classifier(args.classifier) if calibration else make_classifier(args.classifier)
    hal, sensor, sim = _open(args)
    service = ColorService(sensor, classifier, calibration, offload=False,
                           readings_per_result=args.samples)

    async def read_all():
        for _ in range(args.count):
            result = await service.read()
            if result.error:
                raise AlexError(result.error)
            print(json.dumps(service_dict(result)), flush=True)

    try:
        asyncio.run(read_all())
    finally:
        hal.close()
    return 0
