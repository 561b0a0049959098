"""The host side of the serial link: Session (the Python API), the fault
injector, and the in-process twin port (alextwin://, alexpeer://)."""
from host.link.session import (  # noqa: F401
    LinkError, LinkLost, LinkTimeout, NackError, OutOfRange, ProtocolVersionError,
    Reply, Session, SessionTaken)
