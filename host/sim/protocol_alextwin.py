"""pyserial URL handler for alextwin:// (pyserial imports it by this name)."""
from host.sim.loop_peer import LoopPeerSerial as Serial  # noqa: F401
