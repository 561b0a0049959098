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

from device.calibration import load_calibration
from device.color_service import ColorService, result_to_dict
from device.sensor_setup import open_sensor


def _option(argv, name, default, kind=int):
    if name in argv:
        index = argv.index(name)
        if index + 1 < len(argv):
            return kind(argv[index + 1])
    return default


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    period_ms = _option(argv, "--period-ms", 200)
    count = _option(argv, "--count", None)
    hal_name = _option(argv, "--hal", None, str)
    try:
        hal, sensor, sim = open_sensor(hal_name)
        try:
            calibration = load_calibration()
            classifier = calibration.classifier("default")
        except AlexError as error:
            print("alex-color: %s; classifying against Tab 4.1's own references" % error)
            calibration, classifier = None, make_classifier("default")
        service = ColorService(sensor, classifier, calibration)
        service.on_result(lambda result: print(json.dumps(result_to_dict(result))))
        asyncio.run(service.run(period_ms=period_ms, count=count))
    except AlexError as error:
        print("alex-color: error: %s" % error)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
