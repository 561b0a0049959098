"""The brain slot: what drives the plant, behind one narrow interface.

Per plant step (1 ms) the twin calls step(now_ms, left_ticks, right_ticks);
the brain then holds left_pwm and right_pwm (signed, direction in the sign)
for the next step. Bytes go in with write() and come out with read(), moved
at the UART's pace (115200 baud: 11.52 bytes per ms each way, the Uno's
64-byte transmit buffer), so the Python brain and the firmware in simavr
(tools/uno_sim/, a later brain for this slot) see commands at the same
simulated times. control_ticked says whether the last step ran a control tick,
and trace_row() gives that tick's first nine trace columns.

PythonBrain is the Python virtual Arduino: shared.drive.robot.Robot, the
same robot logic the firmware ports.
"""
from shared.drive.robot import Robot

UNO_TX_BUFFER_BYTES = 64
DEFAULT_BAUD = 115200
BITS_PER_BYTE = 10  # start + 8 data + stop
# Bytes the host writes go on the wire between two steps, where the firmware's
# lockstep stands (host/sim/avr/firmware_brain.py: 4,000 cycles, a quarter of a
# ms, before the next ms begins): the first step after a write has 1.25 ms of
# the line's bytes, 14 at 115200 baud, as the firmware has received by the
# end of that ms. So a 12- to 14-byte command (SET_TELEMETRY, MOVE, TURN,
# GOTO_SETPOINT, HELLO, HEARTBEAT) runs at the same now_ms on both brains,
# not one ms later on this one (issue 17: telemetry's time base moved by 1 ms).
RX_LEAD_US = 250


class PythonBrain:
    name = "python"

    def __init__(self, robot=None, baud=DEFAULT_BAUD, build_id=0xA1E00002):
        self.robot = robot or Robot(build_id=build_id)
        self.millibytes_per_ms = baud * 1000 // BITS_PER_BYTE // 1000  # 11520 at 115200
        self.rx_pending = bytearray()   # host -> robot, not yet through the UART
        self.rx_ring = bytearray()      # through it, waiting for robot.commands_open()
        self.tx_backlog = bytearray()   # robot -> host, in the Uno's transmit buffer
        self.tx_out = bytearray()       # on the wire, for the host to read
        self.rx_budget = 0
        self.tx_budget = 0
        self.control_ticked = False

    @property
    def left_pwm(self):
        return self.robot.left_pwm

    @property
    def right_pwm(self):
        return self.robot.right_pwm

    def power_on(self, now_ms):
        """The board resets: all state lost, the UART buffers empty."""
        self.robot.power_on(now_ms)
        self.rx_pending.clear()
        self.rx_ring.clear()
        self.tx_backlog.clear()

    def write(self, data):
        if not self.rx_pending:         # an idle line: these bytes start it
            self.rx_budget = self.millibytes_per_ms * RX_LEAD_US // 1000
        self.rx_pending += data

    def read(self):
        data = bytes(self.tx_out)
        self.tx_out.clear()
        return data

    def step(self, now_ms, left_ticks, right_ticks):
        """One millisecond of the sketch's loop (firmware_arduino/alex/alex.ino):
        control() and the motors, then the received bytes if the robot takes
        commands now (they wait in the UART's ring while the next control
        tick is near), then telemetry."""
        robot = self.robot
        robot.control(now_ms, left_ticks, right_ticks)
        robot.after_control()
        self.control_ticked = robot.ticked
        if self.rx_pending:
            self.rx_budget += self.millibytes_per_ms
            count = min(len(self.rx_pending), self.rx_budget // 1000)
            if count:
                self.rx_budget -= count * 1000
                self.rx_ring += self.rx_pending[:count]
                del self.rx_pending[:count]
        if self.rx_ring and robot.commands_open(now_ms):
            chunk = bytes(self.rx_ring)
            self.rx_ring.clear()
            self.tx_backlog += robot.receive(chunk, now_ms)
        room = max(0, UNO_TX_BUFFER_BYTES - len(self.tx_backlog))
        telemetry = robot.telemetry(now_ms, room)
        if telemetry:
            self.tx_backlog += telemetry
        if self.tx_backlog:
            self.tx_budget += self.millibytes_per_ms
            count = min(len(self.tx_backlog), self.tx_budget // 1000)
            if count:
                self.tx_budget -= count * 1000
                self.tx_out += self.tx_backlog[:count]
                del self.tx_backlog[:count]
        else:
            self.tx_budget = 0

    def trace_row(self):
        brain = self.robot.brain
        return (brain.state, brain.last_left, brain.last_right, brain.left_pwm,
                brain.right_pwm, brain.x_mm(), brain.y_mm(), brain.heading_mdeg())


def late_summary(brain):
    """The summary's words on the firmware's late control ticks ("" for the
    Python brain, which has no lockstep window to miss)."""
    if not hasattr(brain, "late_ticks"):
        return ""
    text = ", firmware late ticks %d" % brain.late_ticks
    causes = getattr(brain, "late_causes", ())
    if causes:
        text += " (first at %d ms: %s)" % causes[0]
    return text
