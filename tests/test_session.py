"""Session over the in-process peer (pyserial loop:// with the peer behind it)."""
import threading
import time

import pytest
import serial

from host.link import (LinkLost, LinkTimeout, NackError, OutOfRange, ProtocolVersionError,
                       Session)
from host.sim.loop_peer import attach_loop_peer, open_loop_peer
from shared.drive.config import DEFAULT_FORWARD_GAINS, DEFAULT_STEERING_GAINS
from shared.protocol import messages as m


@pytest.fixture
def port():
    port = open_loop_peer()
    yield port
    port.alex_peer.close()
    port.close()


def session_on(port, **options):
    options.setdefault("heartbeat_s", 0.1)
    return Session(port=port, timeout_s=0.2, **options)


def test_connect_over_a_pyserial_loop_port():
    port = serial.serial_for_url("loop://", timeout=0.02)  # pyserial's own loop://
    peer = attach_loop_peer(port)                          # ...with the peer behind it
    with session_on(port) as robot:
        assert robot.connected
        assert robot.version["protocol_version"] == m.PROTOCOL_VERSION
        assert robot.version["session_id"] == robot.session_id
        assert robot.ping().name == "ACK"
    peer.close()
    port.close()


def test_the_alexpeer_url_works_anywhere_a_port_name_does():
    with Session("alexpeer://", heartbeat_s=0) as robot:
        assert robot.move(100, 200).name == "ACK"
        assert robot.status()["state_name"] == "MOVING"


def test_version_mismatch_is_refused_with_a_clear_message(port):
    from shared.drive import robot as robot_side
    original = robot_side.COMMANDS[m.ID_HELLO]

    def newer_robot(robot, seq, values, now_ms):
        robot.session_id = values[0]
        return robot.endpoint.reply(seq, "VERSION", (m.PROTOCOL_VERSION + 1, 1, 0, 62,
                                                     values[0]))
    robot_side.COMMANDS[m.ID_HELLO] = newer_robot
    try:
        with pytest.raises(ProtocolVersionError,
                           match="robot speaks protocol version %d.*version %d.*this host is "
                                 "older" % (m.PROTOCOL_VERSION + 1, m.PROTOCOL_VERSION)):
            session_on(port).open()
    finally:
        robot_side.COMMANDS[m.ID_HELLO] = original


def test_no_robot_times_out_with_a_clear_message():
    silent = serial.serial_for_url("loop://", timeout=0.02)
    silent.write = lambda data: len(data)  # nothing answers, nothing echoes
    robot = Session(port=silent, timeout_s=0.05, connect_timeout_s=0.3, heartbeat_s=0)
    started = time.monotonic()
    with pytest.raises(LinkTimeout, match="no answer to HELLO"):
        robot.open()
    assert time.monotonic() - started < 2


def test_nack_carries_the_error_name_and_state_is_unchanged(port):
    with session_on(port) as robot:
        robot.move(1000, 100)
        with pytest.raises(NackError) as caught:
            robot.turn(90)
        assert caught.value.error == m.ERR_BUSY and "busy" in str(caught.value)
        assert robot.status()["state_name"] == "MOVING"
        with pytest.raises(NackError, match="value out of range.*distance_mm must be -5000..5000"):
            robot.request("MOVE", (9000, 100), validate=False)
        with pytest.raises(OutOfRange, match="distance_mm=9000"):
            robot.move(9000, 100)


def test_lost_replies_are_retransmitted_with_the_same_seq_and_not_re_executed(port):
    peer = port.alex_peer
    deliver = peer.deliver
    dropped = []

    def lossy(data):  # the first reply to MOVE vanishes
        if not dropped and is_ack_of(data, "MOVE"):
            dropped.append(data)
            return
        deliver(data)
    with session_on(port, heartbeat_s=0) as robot:
        peer.deliver = lossy
        assert robot.move(200, 100).name == "ACK"
        assert dropped
        assert robot.stats.retries == 1
        assert peer.responder.executed["MOVE"] == 1
        assert peer.responder.endpoint.duplicates == 1


def is_ack_of(data, command):
    from shared.protocol.frame import FrameDecoder
    ack = m.BY_NAME["ACK"].msg_id
    return any(f.msg_id == ack and f.payload[0] == m.BY_NAME[command].msg_id
               for f in FrameDecoder().feed(data))


def test_retransmit_is_bounded(port):
    with session_on(port, heartbeat_s=0, retries=2) as robot:
        port.alex_peer.deliver = lambda data: None  # the robot's replies never arrive
        started = time.monotonic()
        with pytest.raises(LinkTimeout, match="after 3 attempts"):
            robot.ping()
        assert 0.5 <= time.monotonic() - started < 1.5
        assert robot.stats.timeouts == 1 and robot.stats.retries == 2


def test_telemetry_by_callback_and_iterator_while_commands_run(port):
    received = []
    with session_on(port, on_telemetry=received.append) as robot:
        robot.set_telemetry(100)
        robot.move(300, 300)
        samples = []
        for sample in robot.telemetry(timeout_s=1):
            samples.append(sample)
            robot.ping()  # commands are not blocked by the stream
            if len(samples) == 30:
                break
        assert len(samples) == 30
        assert any(s["state"] == m.STATE_MOVING for s in samples)
        assert len(received) >= 30
        assert robot.stats.lost_telemetry == 0


def test_telemetry_gaps_count_as_lost(port):
    peer = port.alex_peer
    deliver = peer.deliver
    count = [0]

    def drop_every_fifth_telemetry(data):
        if data[-1] == 0 and len(data) == 42:
            count[0] += 1
            if count[0] % 5 == 0:
                return
        deliver(data)
    with session_on(port) as robot:
        peer.deliver = drop_every_fifth_telemetry
        robot.set_telemetry(200)
        time.sleep(0.6)
        robot.set_telemetry(0)
        time.sleep(0.05)
        stats = robot.link_stats()
        assert stats["telemetry"] > 50
        assert abs(stats["lost_telemetry"] - count[0] // 5) <= 1


def test_clean_close_sends_stop(port):
    with session_on(port) as robot:
        robot.move(2000, 100)
    responder = port.alex_peer.responder
    assert responder.executed.get("STOP") == 1
    assert responder.state == m.STATE_STOPPED


def test_heartbeat_keeps_a_long_motion_alive_and_silence_stops_it(port):
    responder = port.alex_peer.responder
    with session_on(port, heartbeat_s=0.1, watchdog_ms=800) as robot:
        robot.move(3000, 100)
        time.sleep(1.2)
        assert responder.state == m.STATE_MOVING  # 1.2 s > 800 ms: heartbeats kept it going
        assert responder.executed["HEARTBEAT"] >= 4
        robot._closing = True  # the host process hangs: no more heartbeats
        # The twin keeps the wall clock, unless a loaded machine starves its
        # thread: then its time slips, so wait for the stop rather than sleep.
        deadline = time.monotonic() + 5.0
        while responder.state != m.STATE_STOPPED and time.monotonic() < deadline:
            time.sleep(0.05)
        assert responder.state == m.STATE_STOPPED and responder.watchdog_stops == 1
        # the watchdog's 800 ms ran on the twin's clock after the last heartbeat
        assert port.alex_peer.twin.now_ms - responder.endpoint.last_rx_ms > 800
        robot._closing = False


def test_board_reset_is_detected_and_the_session_restored(port):
    with session_on(port, heartbeat_s=0.05) as robot:
        robot.set_telemetry(50)
        port.alex_peer.reset_board()
        deadline = time.monotonic() + 3
        while robot.stats.resets_detected == 0 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert robot.stats.resets_detected == 1
        time.sleep(0.2)
        responder = port.alex_peer.responder
        assert responder.session_id == robot.session_id
        assert responder.telemetry_rate_hz == 50
        assert robot.ping().name == "ACK"


def test_a_reset_is_caught_at_the_next_motion_command_and_everything_restored(port):
    events = []
    responder = port.alex_peer.responder
    # heartbeat_s long: only the robot's "no session" NACK can reveal the reset
    with session_on(port, heartbeat_s=30, watchdog_ms=900, on_event=events.append) as robot:
        robot.set_gains(kp_f=9.5, fuzzy=True)
        robot.set_params(track_um=150000)
        robot.set_telemetry(20)
        gains = responder.brain.applied_gains().to_wire()
        params = responder.brain.params.to_wire()
        port.alex_peer.reset_board()
        responder = port.alex_peer.responder
        assert responder.session_id == 0 and responder.brain.applied_gains().to_wire() != gains
        assert robot.move(500, 100).name == "ACK"  # NACKed, recovered, sent again
        assert robot.stats.resets_detected == 1 and robot.stats.nacks == 1
        assert responder.session_id == robot.session_id
        assert responder.watchdog_ms == 900
        assert responder.brain.applied_gains().to_wire() == gains
        assert responder.brain.params.to_wire() == params
        assert responder.telemetry_rate_hz == 20
        assert responder.state == m.STATE_MOVING and responder.executed["MOVE"] == 1
        assert len(events) == 1 and events[0].startswith(
            "the robot reset (it NACKed MOVE: no session); said HELLO again, restored "
            "the heartbeat watchdog (900 ms), the parameters, the gains, telemetry at 20 Hz")
    assert "If nobody reset it: the supply dipped" in events[0]   # what to look at


def test_a_reset_is_caught_by_the_periodic_heartbeat_while_commands_flow(port):
    """The reviewer's reset_poll.py: polling status never starves the heartbeat."""
    with session_on(port, heartbeat_s=0.1, watchdog_ms=700) as robot:
        port.alex_peer.reset_board()
        deadline = time.monotonic() + 1.0
        while robot.stats.resets_detected == 0 and time.monotonic() < deadline:
            robot.status()
        assert robot.stats.resets_detected == 1
        responder = port.alex_peer.responder
        assert responder.session_id == robot.session_id and responder.watchdog_ms == 700


def test_a_reset_robot_refuses_motion_from_a_raw_client(port):
    with session_on(port, heartbeat_s=0) as robot:
        port.alex_peer.reset_board()
        with pytest.raises(NackError, match="no session.*reset") as caught:
            robot.request("MOVE", (100, 100), recover=False)  # no recovery allowed
        assert caught.value.error == m.ERR_NO_SESSION
        assert port.alex_peer.responder.state == m.STATE_IDLE


def test_wrong_types_and_non_finite_gains_are_out_of_range_not_raw_errors(port):
    with session_on(port) as robot:
        sent = robot.stats.sent
        with pytest.raises(OutOfRange, match="distance_mm must be a whole number"):
            robot.move(1.5, 100)
        with pytest.raises(OutOfRange, match="speed_mm_s must be a whole number"):
            robot.move(100, "fast")
        for bad in (float("nan"), float("inf"), float("-inf"), 1e400):
            with pytest.raises(OutOfRange, match="kp_f must be a finite number"):
                robot.set_gains(kp_f=bad)
        assert robot.stats.sent == sent + 4  # only the GET_GAINS of set_gains went out
        assert robot.gains()["kp_f"] == DEFAULT_FORWARD_GAINS[0]


def test_close_reports_an_unconfirmed_stop(port):
    events = []
    robot = session_on(port, heartbeat_s=0, on_event=events.append)
    robot.open()
    robot.move(2000, 100)
    port.write = lambda data: len(data)  # the link dies: STOP never arrives
    assert robot.close() is False
    assert len(events) == 1 and "STOP on close was not confirmed" in events[0]
    assert "may still be moving" in events[0]


def test_a_vanished_port_is_reopened(tmp_path):
    robot = Session("alexpeer://", timeout_s=0.1, heartbeat_s=0.05, reconnect_timeout_s=3)
    with robot:
        old_port = robot._port
        old_port.close()  # like a USB cable pulled and plugged back
        deadline = time.monotonic() + 3
        while robot.stats.reconnects == 0 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert robot.stats.reconnects == 1
        assert robot._port is not old_port
        assert robot.ping().name == "ACK"


def test_one_empty_read_is_not_a_lost_link(port):
    """A pty on a loaded machine may report data and then give none once:
    pyserial raises for it, and a session must not drop its link over it."""
    events = []
    with session_on(port, on_event=events.append) as robot:
        real_read = port.read
        hiccups = []

        def read_once_failing(size=1):
            if not hiccups:
                hiccups.append(size)
                raise serial.SerialException("device reports readiness to read but returned "
                                             "no data (device disconnected or multiple access "
                                             "on port?)")
            return real_read(size)
        port.read = read_once_failing
        deadline = time.monotonic() + 3
        while not hiccups and time.monotonic() < deadline:
            time.sleep(0.01)
        assert hiccups
        assert robot.ping().name == "ACK"
        assert robot.stats.reconnects == 0 and robot.connected
    assert not any("link lost" in event for event in events), events


def test_a_read_that_keeps_failing_is_a_lost_link_with_its_reason():
    events = []
    robot = Session("alexpeer://", timeout_s=0.1, heartbeat_s=0.05, reconnect_timeout_s=3,
                    on_event=events.append)
    with robot:
        port = robot._port

        def broken_read(size=1):
            raise serial.SerialException("read failed: [Errno 5] Input/output error")
        port.read = broken_read
        deadline = time.monotonic() + 3
        while robot.stats.reconnects == 0 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert robot.stats.reconnects == 1
        assert robot.ping().name == "ACK"
    lost = [event for event in events if "link lost" in event]
    assert lost and "(read failed: [Errno 5] Input/output error)" in lost[0], events


def test_commands_from_two_threads_are_serialised(port):
    with session_on(port) as robot:
        errors = []

        def pinger():
            try:
                for _ in range(100):
                    robot.ping()
            except Exception as error:  # pragma: no cover - the assertion shows it
                errors.append(error)
        threads = [threading.Thread(target=pinger) for _ in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert not errors
        assert robot.stats.retries == 0 and robot.stats.unmatched == 0


def test_gains_travel_as_q16_and_come_back(port):
    with session_on(port) as robot:
        gains = robot.gains()
        assert gains["kp_f"] == DEFAULT_FORWARD_GAINS[0] and gains["fuzzy"] is False
        assert gains["kp_a"] == DEFAULT_STEERING_GAINS[0]
        assert abs(gains["ki_f"] - DEFAULT_FORWARD_GAINS[1]) < 1 / 65536
        assert abs(gains["kd_a"] - DEFAULT_STEERING_GAINS[2]) < 1 / 65536
        robot.set_gains(kp_f=9.5, fuzzy=True, ke=0.5)
        again = robot.gains()
        assert again["kp_f"] == 9.5 and again["fuzzy"] is True and again["ke"] == 0.5
        with pytest.raises(OutOfRange, match="unknown gain"):
            robot.set_gains(kp=1)
        with pytest.raises(OutOfRange, match="out of range"):
            robot.set_gains(kp_f=-1)


def test_disconnected_refuses_motion_until_clear():
    with Session("alexpeer://?hold=right", timeout_s=0.2, heartbeat_s=0) as robot:
        robot.move(1000, 200)
        deadline = time.monotonic() + 3
        while robot.status()["state_name"] != "DISCONNECTED" and time.monotonic() < deadline:
            time.sleep(0.02)
        with pytest.raises(NackError, match="disconnected.*send CLEAR first") as caught:
            robot.move(100)
        assert caught.value.error == m.ERR_DISCONNECTED
        robot.clear()
        assert robot.move(100).name == "ACK"


def test_closed_session_refuses_commands(port):
    robot = session_on(port, heartbeat_s=0)
    robot.open()
    robot.close()
    with pytest.raises(LinkLost):
        robot.ping()


def test_socket_urls_work_too():
    """pyserial's socket:// (a robot behind a TCP serial bridge), on loopback."""
    import socket
    from host.sim.loop_peer import PeerLink
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    server.settimeout(5)
    done = threading.Event()

    def bridge():
        conn, _ = server.accept()
        conn.settimeout(0.05)
        peer = PeerLink(conn.sendall)
        while not done.is_set():
            try:
                data = conn.recv(4096)
            except socket.timeout:
                continue
            except OSError:
                break
            if not data:
                break
            peer.from_host(data)
        peer.close()
        conn.close()
    thread = threading.Thread(target=bridge, daemon=True)
    thread.start()
    url = "socket://127.0.0.1:%d" % server.getsockname()[1]
    try:
        with Session(url, timeout_s=0.3, heartbeat_s=0) as robot:
            assert robot.ping().name == "ACK"
            assert robot.params()["ticks_per_rev"] == 192
    finally:
        done.set()
        thread.join(timeout=3)
        server.close()


def test_a_slow_telemetry_callback_does_not_delay_commands(port):
    def slow(sample):
        time.sleep(0.05)
    with session_on(port, on_telemetry=slow) as robot:
        robot.set_telemetry(200)
        time.sleep(0.2)
        started = time.perf_counter()
        for _ in range(20):
            robot.ping()
        assert (time.perf_counter() - started) / 20 < 0.02
        assert robot.stats.retries == 0
        robot.set_telemetry(0)


def test_a_failing_callback_is_counted_not_fatal(port):
    def broken(sample):
        raise RuntimeError("user bug")
    with session_on(port, on_telemetry=broken) as robot:
        robot.set_telemetry(100)
        time.sleep(0.2)
        robot.set_telemetry(0)
        assert robot.stats.callback_errors > 5
        assert robot.ping().name == "ACK"
