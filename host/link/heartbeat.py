"""The heartbeat: HEARTBEAT every heartbeat_s, busy or not, so the robot's
watchdog stays armed and a board reset is noticed within one period even
while commands flow (commands feed the watchdog too, but only HEARTBEAT and
motion/SET_* tell of a reset). While the link is down it reconnects."""
import threading

from host.link.errors import LinkError, LinkTimeout, NackError


class Heartbeat:
    def __init__(self, session):
        self.session = session
        self.last_time = 0.0  # when the last HEARTBEAT went out (monotonic)
        self._thread = None

    def start(self):
        if self.session.heartbeat_s and not self._thread:
            self._thread = threading.Thread(target=self._loop, name="alex-heartbeat",
                                            daemon=True)
            self._thread.start()

    def join(self):
        thread = self._thread
        if thread and thread is not threading.current_thread():
            thread.join(timeout=2)
        self._thread = None

    def _loop(self):
        session = self.session
        while not session._closing:
            # Until the next beat is due, and no longer: a fixed poll would
            # add up to its own period to every gap the robot sees.
            due_s = self.last_time + session.heartbeat_s - session.clock.monotonic()
            session.clock.sleep(min(max(due_s, 0.001), 0.05))
            if session._closing:
                return
            if session.clock.monotonic() - self.last_time < session.heartbeat_s:
                continue
            if not session.connected:
                self._reconnect()
            elif session._lock.acquire(timeout=0.05):  # else a command is in flight
                try:
                    self._beat()
                finally:
                    session._lock.release()

    def _reconnect(self):
        session = self.session
        if session.auto_reconnect and not session._closing:
            try:
                session._reconnect_in_background()
            except LinkError:
                pass  # commands now fail fast; keep trying in the background

    def _beat(self):
        session = self.session
        if session._closing or not session.connected or session.taken_by_another is not None:
            return
        self.last_time = session.clock.monotonic()
        self.beat_now()

    def beat_now(self):
        """One HEARTBEAT, now (the thread's, or a simulated clock's: the twin's
        scripts beat on simulated time, host/sim/sim_port.py)."""
        session = self.session
        try:
            session.request("HEARTBEAT", (session.session_id, session.watchdog_ms))
        except NackError:
            pass
        except LinkTimeout:
            session._lost("no reply to HEARTBEAT")
        except LinkError:
            pass
