"""The host side of the serial link: Session (the Python API), the fault
injector, and the in-process twin port (alextwin://, alexpeer://)."""
from host.link.session import (  # noqa: F401
    LinkError, LinkLost, LinkTimeout, NackError, OutOfRange, ProtocolVersionError,
    Reply, Session, SessionTaken)

# One concept per file: transport.py (the port, reopening it, framing),
# channel.py (seq, retries, reply matching, the reset-recovery step),
# handshake.py (HELLO at connect and after a reset, or giving way to another
# host), reconnect.py (a link that went down), heartbeat.py, telemetry.py,
# robot_api.py (move, turn, goto, gains, status), gains.py (the wire's gains
# and the one on/off parser), errors.py, stats.py, and session.py, which puts
# them together: open, close and request().
