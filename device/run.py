"""The Pi's colour service as a program (what alex.service runs):

    python -m device.run [--period-ms 200] [--count N] [--hal NAME]

It reads the TCS3200 on the HAL that --hal or $ALEX_HAL names (lgpio by default),
classifies with the calibration at $ALEX_COLOR_CALIBRATION (or Tab 4.1's
references when there is none yet) and prints one JSON line per result, which
systemd's journal keeps: `journalctl -u alex -f`.
"""
import json
import sys

try:
    import asyncio
except ImportError:
    import uasyncio as asyncio

from shared.color import make_classifier
from shared.errors import AlexError

from device.calibration import sensor_calibration
from device.color_service import ColorService, result_to_dict
from device.sensor_setup import open_sensor


USAGE = "usage: python -m device.run [--period-ms MS] [--count N] [--hal NAME]"
MAX_PERIOD_MS = 3600 * 1000
# option: (what it holds, converter, lowest allowed, highest allowed)
OPTIONS = {"--period-ms": ("a period in ms", int, 1, MAX_PERIOD_MS),
           "--count": ("a count", int, 1, None),
           "--hal": ("a HAL back-end name", str, None, None)}


class UsageError(AlexError):
    """A bad command line."""


def parse_args(argv):
    """{"--period-ms": 200, "--count": None, "--hal": None} from argv; any
    unknown option, missing or bad value is a UsageError (argparse is not on
    every MicroPython port)."""
    values = {"--period-ms": 200, "--count": None, "--hal": None}
    i = 0
    while i < len(argv):
        name = argv[i]
        if name in ("-h", "--help"):
            raise UsageError(USAGE)
        if name not in OPTIONS:
            raise UsageError("unknown argument %r; %s" % (name, USAGE))
        what, kind, lowest, highest = OPTIONS[name]
        if i + 1 >= len(argv):
            raise UsageError("%s needs %s; %s" % (name, what, USAGE))
        text = argv[i + 1]
        try:
            value = kind(text)
        except ValueError:
            raise UsageError("%s must be %s (a whole number), not %r" % (name, what, text))
        if lowest is not None and value < lowest:
            raise UsageError("%s must be at least %d, not %r" % (name, lowest, text))
        if highest is not None and value > highest:
            raise UsageError("%s must be at most %d (an hour), not %r" % (name, highest, text))
        values[name] = value
        i += 2
    return values


def _error(text):
    sys.stderr.write(text + "\n")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    try:
        options = parse_args(argv)
    except UsageError as error:
        _error("alex-color: error: %s" % error)
        return 2
    try:
        calibration = sensor_calibration()      # a corrupt file is an error, never skipped
        if calibration is None:
            _error("alex-color: no calibration yet (run `alex color calibrate`); classifying "
                   "against Tab 4.1's own references")
            classifier = make_classifier("default")
        else:
            classifier = calibration.classifier("default")
        hal, sensor, sim = open_sensor(options["--hal"])
        service = ColorService(sensor, classifier, calibration)
        service.on_result(lambda result: print(json.dumps(result_to_dict(result))))
        try:
            asyncio.run(service.run(period_ms=options["--period-ms"], count=options["--count"]))
        finally:
            hal.close()
    except AlexError as error:
        _error("alex-color: error: %s" % error)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
