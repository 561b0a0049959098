"""The colour service: an asyncio task that reads the TCS3200, classifies the
reading and publishes the result, on request or periodically. The same code
runs on the Pi (lgpio), on a MicroPython board and in the twin (sim HAL).

    service = ColorService(sensor, classifier, calibration)
    result = await service.read()                  # on request
    subscription = service.subscribe()
    task = asyncio.create_task(service.run(period_ms=200))
    result = await subscription.next(timeout_ms=1000)

A result carries the colour, confidence and memberships, the raw reading
(Hz and µs per channel: the mean of the readings fused into it), the
normalised intensities when calibrated, the readings themselves and how long
they took. A sensor fault is published too (result.error)
rather than killing the task: the caller (the mission runner, future twin work) decides.

The console (`alex console`, command `color`), and the mission runner once it exists, call
read() or subscribe(); neither needs to know which HAL is underneath.
"""
try:
    import asyncio
except ImportError:      # very old MicroPython ports
    import uasyncio as asyncio

from collections import namedtuple

from shared.errors import AlexError

from device.tcs3200 import hz_tuple, mean_reading

# Readings fused into one result (their joint likelihood: classifier's
# classify_readings_hz). One reading carries ~3 % noise per channel, at which
# a dim orange card with stray light can pass for red and a dim purple for a
# lit black (docs/results.md); two readings of the same card halve the
# noise's variance, for one more ~20 ms reading.
DEFAULT_READINGS_PER_RESULT = 2

# reading: the readings' mean (for display); readings: each ColorReading fused
ServiceResult = namedtuple("ServiceResult", (
    "color", "confidence", "memberships", "reading", "normalised", "error", "sequence",
    "readings"))


class ColorServiceTimeout(AlexError):
    """No result was published within the wait."""


class Subscription:
    """The latest results for one subscriber, oldest dropped beyond `depth`."""

    def __init__(self, service, depth=8):
        self._service = service
        self._depth = depth
        self._pending = []
        self._event = asyncio.Event()

    def _put(self, result):
        self._pending.append(result)
        if len(self._pending) > self._depth:
            self._pending.pop(0)
        self._event.set()

    def pending(self):
        return len(self._pending)

    async def next(self, timeout_ms=None):
        if not self._pending:
            self._event.clear()
            if timeout_ms is None:
                await self._event.wait()
            else:
                try:
                    await asyncio.wait_for(self._event.wait(), timeout_ms / 1000)
                except asyncio.TimeoutError:
                    raise ColorServiceTimeout("no colour result within %d ms" % timeout_ms)
        return self._pending.pop(0)

    def close(self):
        self._service.unsubscribe(self)


class ColorService:
    def __init__(self, sensor, classifier, calibration=None, offload=None,
                 readings_per_result=DEFAULT_READINGS_PER_RESULT):
        """offload: run the blocking sensor read in a worker thread (default: on
        CPython, where asyncio.to_thread exists), so other tasks keep running.
        readings_per_result: readings of the card fused into each published result."""
        if readings_per_result < 1:
            raise ValueError("readings_per_result must be >= 1, got %r" % (readings_per_result,))
        self.readings_per_result = readings_per_result
        self.sensor = sensor
        self.classifier = classifier
        self.calibration = calibration
        if offload is None:
            offload = hasattr(asyncio, "to_thread")
        self.offload = offload
        self._subscribers = []
        self._callbacks = []
        self._lock = asyncio.Lock()
        self._sequence = 0
        self.running = False
        self.last = None

    def subscribe(self, depth=8):
        subscription = Subscription(self, depth)
        self._subscribers.append(subscription)
        return subscription

    def unsubscribe(self, subscription):
        if subscription in self._subscribers:
            self._subscribers.remove(subscription)

    def on_result(self, callback):
        """callback(result), called for every published result."""
        self._callbacks.append(callback)

    def classify_readings(self, readings):
        """(verdict, normalised, mean reading) of readings of one card at one
        pose, fused by the classifier's joint likelihood."""
        mean = readings[0] if len(readings) == 1 else mean_reading(readings)
        hz = hz_tuple(mean)
        normalised = self.calibration.normalised(hz) if self.calibration else None
        verdict = self.classifier.classify_readings_hz([hz_tuple(r)[:3] for r in readings])
        return verdict, normalised, mean

    def classify_reading(self, reading):
        verdict, normalised, _ = self.classify_readings([reading])
        return verdict, normalised

    def _read_several(self):
        return [self.sensor.read() for _ in range(self.readings_per_result)]

    async def _read_sensor(self):
        if self.offload:
            return await asyncio.to_thread(self._read_several)
        return self._read_several()

    async def read(self, publish=True):
        """One reading, classified; published to subscribers unless publish=False.
        Sensor faults come back as a result with .error set, colour 'unknown'."""
        async with self._lock:
            self._sequence += 1
            try:
                readings = await self._read_sensor()
            except AlexError as error:
                result = ServiceResult("unknown", 0.0, {}, None, None, str(error), self._sequence,
                                       ())
            else:
                verdict, normalised, mean = self.classify_readings(readings)
                result = ServiceResult(verdict.color, verdict.confidence, verdict.memberships,
                                       mean, normalised, None, self._sequence, tuple(readings))
        self.last = result
        if publish:
            self._publish(result)
        return result

    def _publish(self, result):
        for subscription in self._subscribers:
            subscription._put(result)
        for callback in self._callbacks:
            callback(result)

    async def run(self, period_ms=200, count=None):
        """Read every period_ms (count readings, or until stop())."""
        self.running = True
        done = 0
        try:
            while self.running and (count is None or done < count):
                await self.read()
                done += 1
                if count is not None and done >= count:
                    break               # the last reading: no period to wait out
                await asyncio.sleep(period_ms / 1000)
        finally:
            self.running = False

    def stop(self):
        self.running = False


def make_color_service(hal_name=None, pins=None, calibration_path=None, classifier="default",
                       scene=None, hal_options=None, offload=None):
    """Everything wired: (service, sim). The HAL is hal_name or $ALEX_HAL;
    the calibration is device.calibration.sensor_calibration(calibration_path)
    (when there is none yet the readings are compared with Tab 4.1 as they are;
    a corrupt file is an error, never skipped).
    sim is the SimTCS3200 on the sim back-end (move sim.scene), else None.
    This is what `alex console`'s `color` command calls (and the mission runner will)."""
    from shared.color import make_classifier

    from device.calibration import sensor_calibration
    from device.sensor_setup import open_sensor
    calibration = sensor_calibration(calibration_path)     # before a pin is claimed
    hal, sensor, sim = open_sensor(hal_name, pins, scene, hal_options=hal_options)
    chosen = calibration.classifier(classifier) if calibration else make_classifier(classifier)
    return ColorService(sensor, chosen, calibration, offload), sim


def result_to_dict(result, digits=3):
    """A ServiceResult as plain data (for JSON, the console, logs)."""
    out = {"color": result.color, "confidence": round(result.confidence, digits),
           "memberships": dict((k, round(v, digits)) for k, v in result.memberships.items()),
           "sequence": result.sequence}
    if result.error:
        out["error"] = result.error
    if result.reading is not None:
        reading = result.reading
        out["hz"] = dict((c.channel, round(c.frequency_hz, 1)) for c in reading[:4])
        out["period_us"] = dict((c.channel, round(c.period_us, 2)) for c in reading[:4])
        # one full R, G, B and clear reading (the longest, if several were
        # fused: the figure the 30 ms budget is for), and all of them
        times = [r.time_us for r in result.readings] or [reading.time_us]
        out["reading_us"] = max(times)
        out["readings"] = len(times)
        out["result_us"] = sum(times)
    if result.normalised is not None:
        out["normalised"] = [round(x, digits) for x in result.normalised]
    return out
