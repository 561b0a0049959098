"""The rescue mission: ALEX on a hilly maze, victims read by colour.

The scene (drawn from the seed): a route of the seed's setpoints (GOTO LF,
F, ...), and at some of the stops a colour card on the floor, a victim (red,
green) or a distractor, at a distance and under a light that vary. The robot
is the twin with ALEX's default configuration, driven through the real
protocol (Session over host/sim/sim_port.py, on simulated time); at each
stop the Pi's side reads the card through the simulated TCS3200 (the
device/ driver on the sim HAL) and the default colour classifier.

run_mission() returns the summary; `alex demo` prints it as a table.
"""
import asyncio
import math
import random

from shared.color import VICTIMS, make_classifier
from shared.color.table41 import COLORS
from shared.drive.config import CONTROL_PERIOD_MS
from shared.protocol import messages as m

from host.link.session import Session
from host.sim.build import make_twin
from host.sim.sim_port import SimClock, SimTimePort

ROUTE_LEGS = 10
CARD_STOPS = 6
SPEED_MM_S = 200
LEG_TIMEOUT_S = 30.0
POLL_S = 0.05
CARD_DISTANCE_CM = (2.0, 8.0)
CARD_GAIN = (0.7, 1.3)
SENSOR_NOISE = 0.03
# Setpoints a route may take: mostly forward, so the robot crosses the maze's terrain.
ROUTE_CHOICES = ("F", "F", "F", "LF", "RF", "L", "R")


class Stop:
    def __init__(self, leg, setpoint, card, distance_cm, gain):
        self.leg = leg
        self.setpoint = setpoint
        self.card = card            # the colour on the floor, or None
        self.distance_cm = distance_cm
        self.gain = gain


def make_scene(seed):
    rng = random.Random("alex-mission:%d" % seed)
    route = [rng.choice(ROUTE_CHOICES) for _ in range(ROUTE_LEGS)]
    card_legs = sorted(rng.sample(range(ROUTE_LEGS), CARD_STOPS))
    cards = list(VICTIMS) + [rng.choice(COLORS) for _ in range(CARD_STOPS - len(VICTIMS))]
    rng.shuffle(cards)
    stops = []
    for leg, setpoint in enumerate(route):
        card = cards[card_legs.index(leg)] if leg in card_legs else None
        stops.append(Stop(leg, setpoint, card, rng.uniform(*CARD_DISTANCE_CM),
                          rng.uniform(*CARD_GAIN)))
    return stops


class CardReader:
    """The Pi's colour pipeline on the sim HAL: TCS3200 driver, default classifier."""

    def __init__(self, seed):
        from device.color_service import ColorService
        from device.sensor_setup import open_sensor
        self.hal, sensor, self.sim = open_sensor("sim", hal_options={"seed": seed + 1})
        self.service = ColorService(sensor, make_classifier("default"), None, offload=False)

    def read(self, stop):
        scene = self.sim.scene
        scene.color = stop.card
        scene.distance_cm = stop.distance_cm
        scene.gain = stop.gain
        scene.noise = SENSOR_NOISE
        result = asyncio.run(self.service.read(publish=False))
        return result.color, result.confidence

    def close(self):
        self.hal.close()


def run_mission(seed=0, course="maze", progress=None, record=None, structure=None,
                firmware=None):
    """Drives the route; returns the summary dict. progress(text) gets a line
    per leg; record(twin) is called every control tick (for plots); structure
    overrides ALEX's loop structure ("single" is the seed's); firmware, an AVR
    ELF, is the brain in simavr instead of the Python one."""
    stops = make_scene(seed)
    twin = make_twin(course, seed, structure=structure, on_tick=record, firmware=firmware)
    port = SimTimePort(twin, grid_ms=CONTROL_PERIOD_MS)  # commands on the control grid
    session = Session(port=port, heartbeat_s=0, boot_wait_s=0, timeout_s=1.0, retries=1,
                      auto_reconnect=False, session_id=1)
    clock = SimClock(port, session)
    reader = CardReader(seed)
    legs = []
    disconnects = 0
    try:
        session.open()
        for stop in stops:
            start_s = clock.monotonic()
            session.goto(stop.setpoint, SPEED_MM_S)
            status = _wait_idle(session, clock)
            state = status["state_name"]
            if state == "DISCONNECTED":
                disconnects += 1
                session.clear()  # the operator takes over, and hands back
            leg = {"leg": stop.leg + 1, "setpoint": stop.setpoint, "state": state,
                   "seconds": round(clock.monotonic() - start_s, 2),
                   "odometry_mm": [status["x_mm"], status["y_mm"]],
                   "truth_mm": [round(twin.plant.x_mm), round(twin.plant.y_mm)],
                   "card": stop.card, "read": None}
            if stop.card is not None:
                color, confidence = reader.read(stop)
                leg["read"] = color
                leg["confidence"] = round(confidence, 2)
            legs.append(leg)
            if progress:
                progress(_leg_line(leg, len(stops)))
        session.stop()
    finally:
        session.close()
        reader.close()
    summary = _summary(seed, twin, legs, disconnects)
    summary["structure"] = structure or "per_wheel"
    summary["brain"] = "firmware" if firmware else "python"
    return summary


def _wait_idle(session, clock):
    deadline = clock.monotonic() + LEG_TIMEOUT_S
    while True:
        status = session.status()
        if status["state_name"] not in ("TURNING", "MOVING", "DRIVING"):
            return status
        if clock.monotonic() >= deadline:
            session.stop()
            return session.status()
        clock.sleep(POLL_S)


def _leg_line(leg, total):
    text = "leg %2d/%d  goto %-2s  %-12s %5.1f s  at (%5d, %5d) mm" % (
        leg["leg"], total, leg["setpoint"], leg["state"], leg["seconds"],
        leg["truth_mm"][0], leg["truth_mm"][1])
    if leg["card"] is not None:
        mark = "ok" if leg["read"] == leg["card"] else "WRONG"
        text += "  card %-6s read %-7s %s" % (leg["card"], leg["read"], mark)
    return text


def _summary(seed, twin, legs, disconnects):
    victims = [leg for leg in legs if leg["card"] in VICTIMS]
    found = [leg for leg in victims if leg["read"] == leg["card"]]
    false_victims = [leg for leg in legs
                     if leg["read"] in VICTIMS and leg["card"] not in VICTIMS]
    return {
        "seed": seed, "course": twin.course.name,
        "path": [leg["setpoint"] for leg in legs],
        "sim_seconds": round(twin.now_ms / 1000.0, 2),
        "disconnects": disconnects,
        "victims_expected": len(victims),
        "victims_found_correct": len(found),
        "false_victims": len(false_victims),
        "cards_read_correct": sum(1 for leg in legs if leg["card"] and leg["read"] == leg["card"]),
        "cards": sum(1 for leg in legs if leg["card"]),
        "victims": [{"color": leg["card"], "read": leg["read"], "leg": leg["leg"],
                     "position_mm": leg["truth_mm"], "odometry_mm": leg["odometry_mm"]}
                    for leg in victims],
        "final_position_error_mm": round(math.hypot(
            legs[-1]["odometry_mm"][0] - twin.plant.x_mm,
            legs[-1]["odometry_mm"][1] - twin.plant.y_mm), 1) if legs else 0.0,
        "legs": legs,
    }
