#!/usr/bin/env python3
"""Serial-link benchmark: frame overhead, round trip over a real
pty, decoder throughput on CPython and MicroPython, sustained telemetry as a
fraction of a 115200-baud line.

    python tools/bench/bench_link.py [--pings 2000] [--telemetry-s 5] [--json FILE]

The peer is the real `alex peer --pty` in its own process; the host is the
real Session over pyserial. A pty has no baud rate, so for the telemetry
figure the peer paces its output as a 115200-baud UART would (11,520 bytes/s:
10 bits per byte, with a 64-byte transmit buffer like the Uno's, skipping a
telemetry frame that does not fit), and the host counts the bytes of the
valid telemetry frames it decodes per second.
"""
import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)

from host.link import Session  # noqa: E402
from shared.protocol import frame as fr  # noqa: E402
from shared.protocol import messages as m  # noqa: E402

TPACKET_BYTES = 140  # the course's fixed frame: magic, size, 128-byte buffer, XOR
LINE_BYTES_PER_S = 115200 / 10


def start_peer(*extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.Popen([sys.executable, "-m", "host", "peer", "--pty", *extra],
                            stdout=subprocess.PIPE, text=True, cwd=ROOT, env=env)
    return proc, proc.stdout.readline().strip()


def stop_peer(proc):
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=5)


def overhead():
    rows = []
    for spec in m.SPECS:
        wire = fr.frame_length(spec.size)
        rows.append({"name": spec.name, "kind": m.KIND_NAMES[spec.kind], "payload": spec.size,
                     "wire": wire, "overhead": wire - spec.size,
                     "vs_tpacket": round(TPACKET_BYTES / wire, 1)})
    return rows


def percentile(values, fraction):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(fraction * (len(ordered) - 1))))]


def round_trips(pings, baud=None):
    extra = ("--baud", str(baud)) if baud else ()
    proc, path = start_peer(*extra)
    try:
        with Session(path, timeout_s=0.5, heartbeat_s=0) as robot:
            for _ in range(50):
                robot.ping()
            result = {}
            for name, call in (("PING", robot.ping), ("GET_STATUS", robot.status),
                               ("MOVE+STOP", None)):
                samples = []
                for _ in range(pings if name == "PING" else pings // 4):
                    start = time.perf_counter()
                    if call is None:
                        robot.move(100, 500)
                        robot.stop()
                    else:
                        call()
                    samples.append((time.perf_counter() - start) * 1e3)
                if call is None:
                    samples = [s / 2 for s in samples]  # two commands per sample
                result[name] = {"n": len(samples), "p50_ms": round(statistics.median(samples), 3),
                                "p99_ms": round(percentile(samples, 0.99), 3),
                                "max_ms": round(max(samples), 3)}
            result["retries"] = robot.stats.retries
        return result
    finally:
        stop_peer(proc)


def decoder_cpython():
    spec = m.BY_NAME["TELEMETRY"]
    wire = fr.encode_frame(m.TELEMETRY, 1, spec.msg_id, spec.pack(tuple(range(11))))
    data = wire * 50000
    best_feed = best_byte = 0.0
    for _ in range(3):
        decoder = fr.FrameDecoder()
        start = time.perf_counter()
        frames = decoder.feed(data)
        best_feed = max(best_feed, len(data) / (time.perf_counter() - start) / 1e6)
        assert len(frames) == 50000
        decoder = fr.FrameDecoder()
        feed_byte = decoder.feed_byte
        chunk = data[:500000]
        start = time.perf_counter()
        for byte in chunk:
            feed_byte(byte)
        best_byte = max(best_byte, len(chunk) / (time.perf_counter() - start) / 1e6)
    return {"feed_MB_s": round(best_feed, 2), "feed_byte_MB_s": round(best_byte, 2),
            "python": sys.version.split()[0]}


MICROPYTHON_SCRIPT = r"""
import time, gc
from shared.protocol import frame as fr
from shared.protocol import messages as m
spec = m.BY_NAME["TELEMETRY"]
wire = bytes(fr.FrameEncoder().encode(m.TELEMETRY, 1, spec.msg_id, spec.pack(tuple(range(11)))))
data = wire * 2000

def measure():
    d = fr.FrameDecoder()
    feed_byte = d.feed_byte
    for b in data:  # warm-up
        feed_byte(b)
    gc.collect()
    before = gc.mem_alloc()
    for b in data:  # allocation, measured without the clock (ticks_us itself allocates)
        feed_byte(b)
    alloc = gc.mem_alloc() - before
    t = time.ticks_us()
    for b in data:
        feed_byte(b)
    dt = time.ticks_diff(time.ticks_us(), t)
    print("bytes", len(data), "us", dt, "frames", (d.frames - 2000) // 2, "alloc", alloc)

measure()
"""


def decoder_micropython():
    binary = shutil.which("micropython") or os.path.join(os.path.dirname(sys.executable),
                                                        "micropython")
    if not os.path.exists(binary):
        return {"error": "micropython binary not found"}
    env = dict(os.environ)
    env["MICROPYPATH"] = ROOT + os.pathsep + ".frozen"
    best = None
    for _ in range(3):
        out = subprocess.run([binary, "-X", "heapsize=4M", "-c", MICROPYTHON_SCRIPT],
                             capture_output=True, text=True, cwd=ROOT, env=env, timeout=120)
        words = out.stdout.split()
        if out.returncode or len(words) < 8:
            return {"error": out.stdout + out.stderr}
        values = dict(zip(words[::2], map(int, words[1::2])))
        rate = values["bytes"] / values["us"]
        if best is None or rate > best["feed_byte_MB_s"]:
            best = {"feed_byte_MB_s": round(rate, 3), "bytes_allocated": values["alloc"],
                    "frames": values["frames"]}
    version = subprocess.run([binary, "-c", "import sys; print(sys.version)"],
                             capture_output=True, text=True, env=env).stdout.strip()
    best["micropython"] = version
    return best


def telemetry(seconds, rate_hz=500):
    """Telemetry at more than the line can carry, the peer paced as a 115200 UART."""
    proc, path = start_peer("--baud", "115200")
    try:
        frame_bytes = fr.frame_length(m.BY_NAME["TELEMETRY"].size)
        with Session(path, timeout_s=0.5, heartbeat_s=0.5) as robot:
            robot.move(5000, 1000)
            robot.set_telemetry(rate_hz)
            time.sleep(1.0)  # reach the steady state
            robot.drain_telemetry()
            before = robot.link_stats()
            start = time.perf_counter()
            time.sleep(seconds)
            after = robot.link_stats()
            elapsed = time.perf_counter() - start
            robot.set_telemetry(0)
            frames = after["telemetry"] - before["telemetry"]
            lost = after["lost_telemetry"] - before["lost_telemetry"]
            crc = after["crc_errors"] - before["crc_errors"]
        wire_rate = frames * frame_bytes / elapsed
        payload_rate = frames * m.BY_NAME["TELEMETRY"].size / elapsed
        return {"requested_hz": rate_hz, "frames_per_s": round(frames / elapsed, 1),
                "frame_bytes": frame_bytes, "wire_bytes_per_s": round(wire_rate),
                "line_fraction": round(wire_rate / LINE_BYTES_PER_S, 4),
                "payload_bytes_per_s": round(payload_rate),
                "payload_fraction": round(payload_rate / LINE_BYTES_PER_S, 4),
                "lost_by_seq_gap": lost, "crc_errors": crc, "seconds": round(elapsed, 2),
                "line_max_frames_per_s": round(LINE_BYTES_PER_S / frame_bytes, 1)}
    finally:
        stop_peer(proc)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pings", type=int, default=2000)
    parser.add_argument("--telemetry-s", type=float, default=5.0)
    parser.add_argument("--json", metavar="FILE")
    args = parser.parse_args(argv)
    report = {"overhead": overhead()}
    print("frame sizes (bytes on the wire, delimiter included) vs the 140-byte TPacket:")
    for row in report["overhead"]:
        print("  %-16s %-9s payload %2d  wire %2d  overhead %d  (%.1fx smaller)" % (
            row["name"], row["kind"], row["payload"], row["wire"], row["overhead"],
            row["vs_tpacket"]))
    report["round_trip_pty"] = round_trips(args.pings)
    print("round trip over a pty to `alex peer --pty` (unpaced):", report["round_trip_pty"])
    report["round_trip_pty_115200"] = round_trips(args.pings // 2, baud=115200)
    print("round trip, peer paced at 115200 baud:", report["round_trip_pty_115200"])
    report["decoder_cpython"] = decoder_cpython()
    print("decoder, CPython:", report["decoder_cpython"])
    report["decoder_micropython"] = decoder_micropython()
    print("decoder, MicroPython:", report["decoder_micropython"])
    report["telemetry_115200"] = telemetry(args.telemetry_s)
    print("sustained telemetry at 115200 baud:", report["telemetry_115200"])
    if args.json:
        directory = os.path.dirname(args.json)
        if directory:
            os.makedirs(directory, exist_ok=True)
        with open(args.json, "w") as out:
            json.dump(report, out, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
