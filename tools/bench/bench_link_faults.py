#!/usr/bin/env python3
"""Fault benchmark for the serial link: >= 10^6 corrupted frames.

For each trial a random frame from the message table is corrupted and sent
between clean frames:   prev | corrupted | next1 | next2
and the decoder's output is checked:
  * undetected corruption: any decoded frame that is not one of the frames
    actually sent (kind, seq, id and payload compared);
  * recovery: next2 must always decode (the session recovers within one
    frame after the fault); next1 is lost only when the fault destroyed the
    corrupted frame's own delimiter or truncated it (then it merges with next1).

Fault classes: 1, 2 and 3 flipped bits anywhere in the frame body (the
guarantee), bursts of 2..16 bits in UART bit order (LSB first) in the body,
flips that may hit the delimiter, dropped bytes, duplicated bytes, inserted
garbage, truncation. Separately: random garbage chunks between delimiters
(frame-sized, 8..61 non-zero bytes: every size check passes, so only the CRC
and header checks stand between noise and a false frame), and a raw random
byte stream.

--classic also measures the textbook layout, COBS(header|payload|CRC) with
the CRC over the decoded bytes, under the same bit errors, to show why ALEX
puts the CRC over the COBS bytes instead.

    python tools/bench/bench_link_faults.py                # 2.25e6 frames, 2 processes
    python tools/bench/bench_link_faults.py --trials 20000 --jobs 1   # quick

--lead-zero puts one 0x00 before next1, as the robot does before its first
frame after boot and after a rejected chunk (docs/protocol.md, 6.6): a cut
or merged frame then ends there, and next1 survives.
"""
import argparse
import json
import os
import random
import sys
import time
from multiprocessing import Pool

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)

from shared.protocol import frame as fr  # noqa: E402
from shared.protocol import messages as m  # noqa: E402
from shared.protocol.cobs import cobs_decode_into, cobs_encode  # noqa: E402
from shared.protocol.crc16 import crc16  # noqa: E402

BIT_CLASSES = ("flip1", "flip2", "flip3", "burst16")
OTHER_CLASSES = ("flip_any", "drop", "duplicate", "garbage", "truncate")
CLASSES = BIT_CLASSES + OTHER_CLASSES
TYPE_LIMITS = {"B": (0, 255), "b": (-128, 127), "H": (0, 65535), "h": (-32768, 32767),
               "I": (0, 2 ** 32 - 1), "i": (-2 ** 31, 2 ** 31 - 1)}


def frame_pool(rng, count=4000):
    """Random frames: any message, any seq, values anywhere in their type
    (a quarter of them small, since small ints make zero-rich COBS)."""
    pool = []
    for _ in range(count):
        spec = rng.choice(m.SPECS)
        values = []
        for field in spec.fields:
            low, high = TYPE_LIMITS[field[1]]
            if rng.random() < 0.25:
                low, high = max(low, -300), min(high, 300)
            values.append(rng.randint(low, high))
        payload = spec.pack(values)
        seq = rng.randrange(256)
        wire = fr.encode_frame(spec.kind, seq, spec.msg_id, payload)
        pool.append((wire, (spec.kind, seq, spec.msg_id, payload)))
    return pool


def flip_bits(buffer, rng, count, limit_bits):
    for bit in rng.sample(range(limit_bits), count):
        buffer[bit // 8] ^= 1 << (bit % 8)


def burst(buffer, rng, limit_bits):
    length = rng.randrange(2, 17)
    length = min(length, limit_bits)
    start = rng.randrange(limit_bits - length + 1)
    for offset in range(length):
        if offset in (0, length - 1) or rng.random() < 0.5:
            bit = start + offset
            buffer[bit // 8] ^= 1 << (bit % 8)


def corrupt(kind, wire, rng):
    """Returns (corrupted bytes, whether they no longer end in a delimiter)."""
    buffer = bytearray(wire)
    body_bits = (len(wire) - 1) * 8
    if kind == "flip1":
        flip_bits(buffer, rng, 1, body_bits)
    elif kind == "flip2":
        flip_bits(buffer, rng, 2, body_bits)
    elif kind == "flip3":
        flip_bits(buffer, rng, 3, body_bits)
    elif kind == "burst16":
        burst(buffer, rng, body_bits)
    elif kind == "flip_any":
        count = rng.randrange(1, 4)
        flip_bits(buffer, rng, count, len(wire) * 8)
    elif kind == "drop":
        for _ in range(rng.randrange(1, 4)):
            if buffer:
                del buffer[rng.randrange(len(buffer))]
    elif kind == "duplicate":
        for _ in range(rng.randrange(1, 4)):
            at = rng.randrange(len(buffer))
            buffer.insert(at, buffer[at])
    elif kind == "garbage":
        at = rng.randrange(len(buffer) + 1)
        junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 21)))
        buffer[at:at] = junk
    elif kind == "truncate":
        del buffer[rng.randrange(1, len(buffer)):]
    return bytes(buffer), not buffer or buffer[-1] != 0


def run_faults(args):
    seed, trials, classic, lead = args
    lead_bytes = b"\x00" if lead else b""
    rng = random.Random(seed)
    pool = frame_pool(rng)
    results = dict((kind, {"trials": 0, "undetected": 0, "next1_lost": 0, "next2_lost": 0,
                           "next1_lost_delimited": 0}) for kind in CLASSES)
    classic_results = dict((kind, {"trials": 0, "undetected": 0, "crc_only": 0})
                           for kind in BIT_CLASSES)
    classic_pool = classic_frames(pool) if classic else None
    decoder = fr.FrameDecoder()
    for trial in range(trials):
        kind = CLASSES[trial % len(CLASSES)]
        index = rng.randrange(len(pool))
        wire, truth = pool[index]
        prev, next1, next2 = rng.choice(pool), rng.choice(pool), rng.choice(pool)
        bad, structural = corrupt(kind, wire, rng)
        decoder.reset()
        decoder.feed(prev[0])
        got = decoder.feed(bad + lead_bytes + next1[0] + next2[0])
        sent = (truth, next1[1], next2[1])
        keys = [(f.kind, f.seq, f.msg_id, f.payload) for f in got]
        r = results[kind]
        r["trials"] += 1
        if any(key not in sent for key in keys):
            r["undetected"] += 1
        if next2[1] not in keys:
            r["next2_lost"] += 1
        if next1[1] not in keys:
            r["next1_lost"] += 1
            if not structural:
                r["next1_lost_delimited"] += 1
        if classic and kind in BIT_CLASSES:
            cwire, ctruth = classic_pool[index]
            cbad, _ = corrupt(kind, cwire, rng)
            decoded, crc_only = classic_decode(cbad, ctruth, kind == "burst16")
            c = classic_results[kind]
            c["trials"] += 1
            c["crc_only"] += crc_only
            if decoded is not None and decoded != ctruth:
                c["undetected"] += 1
    return results, classic_results, decoder.stats()


def run_garbage(args):
    seed, chunks = args
    rng = random.Random(seed)
    decoder = fr.FrameDecoder()
    getrandbits = rng.getrandbits
    accepted_chunks = 0
    for _ in range(chunks):
        length = 8 + getrandbits(6) % 54  # 8..61
        chunk = bytes(1 + getrandbits(8) % 255 for _ in range(length)) + b"\x00"
        accepted_chunks += len(decoder.feed(chunk))
    # Garbage with a well-formed trailer: only the CRC and the header checks
    # are left to reject it, which measures each layer on its own.
    shaped = fr.FrameDecoder()
    shaped_accepted = 0
    for _ in range(chunks):
        length = 5 + getrandbits(6) % 54  # 5..58 body bytes
        body = bytes(1 + getrandbits(8) % 255 for _ in range(length))
        trailer = bytes(fr.trailer_bytes(getrandbits(16)))
        shaped_accepted += len(shaped.feed(body + trailer + b"\x00"))
    shaped_stats = shaped.stats()
    stream_decoder = fr.FrameDecoder()
    stream = rng.randbytes(chunks * 4) if hasattr(rng, "randbytes") else bytes(
        getrandbits(8) for _ in range(chunks * 4))
    stream_frames = len(stream_decoder.feed(stream))
    stream_stats = stream_decoder.stats()
    return {"chunks": chunks, "accepted": accepted_chunks, "stats": decoder.stats(),
            "stream_bytes": len(stream), "stream_chunks": stream.count(0),
            "stream_accepted": stream_frames, "stream_stats": stream_stats,
            "shaped_chunks": chunks, "shaped_crc_passed": chunks - shaped_stats["crc"],
            "shaped_accepted": shaped_accepted, "shaped_stats": shaped_stats}


# -- the textbook layout, for comparison --------------------------------------

def classic_frames(pool):
    out = []
    for wire, truth in pool:
        kind, seq, msg_id, payload = truth
        raw = bytes([m.PROTOCOL_VERSION, kind, seq, msg_id]) + payload
        crc = crc16(raw)
        out.append((cobs_encode(raw + bytes([crc & 0xFF, crc >> 8])) + b"\x00", truth))
    return out


def classic_decode(wire, truth, burst_class=False):
    """COBS-decode, then check version, id, kind, size and the CRC over the
    decoded bytes. Also says whether the error got past every check but the
    CRC while being heavier than 3 bits in the decoded frame: then only the
    CRC's 2^-16 chance stands between it and an undetected corruption."""
    if wire.count(0) != 1 or wire[-1] != 0:
        return None, 0
    body = wire[:-1]
    raw = bytearray(len(body))
    n = cobs_decode_into(raw, body)
    if n < 6:
        return None, 0
    raw = bytes(raw[:n])
    if raw[0] != m.PROTOCOL_VERSION or m.KIND_OF_ID[raw[3]] != raw[1]:
        return None, 0
    if m.PAYLOAD_SIZE[raw[3]] != n - 6:
        return None, 0
    kind, seq, msg_id, payload = truth
    sent = bytes([m.PROTOCOL_VERSION, kind, seq, msg_id]) + payload
    crc = crc16(sent)
    sent += bytes([crc & 0xFF, crc >> 8])
    diff = [i * 8 + b for i, (x, y) in enumerate(zip(raw, sent)) for b in range(8)
            if (x ^ y) >> b & 1]
    if burst_class:  # beyond the CRC's guarantee: a span of more than 16 bits
        crc_only = 1 if diff and diff[-1] - diff[0] + 1 > 16 else 0
    else:            # beyond the CRC's guarantee: more than 3 bits
        crc_only = 1 if len(diff) > 3 else 0
    if crc16(raw, 0, n - 2) != raw[n - 2] | raw[n - 1] << 8:
        return None, crc_only
    return (raw[1], raw[2], raw[3], raw[4:n - 2]), crc_only


def merge(parts):
    total = None
    for part in parts:
        if total is None:
            total = json.loads(json.dumps(part))
            continue
        for key, value in part.items():
            if isinstance(value, dict):
                for k2, v2 in value.items():
                    if isinstance(v2, dict):
                        for k3, v3 in v2.items():
                            total[key][k2][k3] += v3
                    else:
                        total[key][k2] += v2
            else:
                total[key] += value
    return total


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=2_250_000,
                        help="corrupted frames in total (default 2.25e6: 10^6 of them with "
                             "1-3 flipped bits or a <= 16-bit burst)")
    parser.add_argument("--garbage", type=int, default=1_000_000,
                        help="random frame-sized garbage chunks (default 10^6)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--classic", action="store_true",
                        help="also measure CRC-inside-COBS under the same bit errors")
    parser.add_argument("--lead-zero", action="store_true",
                        help="send one 0x00 before the frame after the corrupted one")
    parser.add_argument("--json", metavar="FILE", help="write the results as JSON")
    args = parser.parse_args(argv)
    started = time.time()
    jobs = max(1, args.jobs)
    fault_args = [(args.seed * 1000 + j, args.trials // jobs + (j < args.trials % jobs), args.classic,
                   args.lead_zero) for j in range(jobs)]
    garbage_args = [(args.seed * 2000 + j, args.garbage // jobs) for j in range(jobs)]
    if jobs > 1:
        with Pool(jobs) as workers:
            fault_parts = workers.map(run_faults, fault_args)
            garbage_parts = workers.map(run_garbage, garbage_args)
    else:
        fault_parts = [run_faults(a) for a in fault_args]
        garbage_parts = [run_garbage(a) for a in garbage_args]
    faults = {}
    for kind in CLASSES:
        faults[kind] = merge([{"x": p[0][kind]} for p in fault_parts])["x"]
    classic = {}
    if args.classic:
        for kind in BIT_CLASSES:
            classic[kind] = merge([{"x": p[1][kind]} for p in fault_parts])["x"]
    garbage = merge(garbage_parts)
    report = {"faults": faults, "classic": classic, "garbage": garbage,
              "seconds": round(time.time() - started, 1), "seed": args.seed,
              "lead_zero": args.lead_zero}
    print_report(report)
    if args.json:
        with open(args.json, "w") as out:
            json.dump(report, out, indent=1, sort_keys=True)
    return 0 if verdict(report) else 1


def verdict(report):
    faults = report["faults"]
    garbage = report["garbage"]
    ok = all(faults[k]["undetected"] == 0 for k in BIT_CLASSES)
    ok = ok and all(faults[k]["next2_lost"] == 0 for k in CLASSES)
    ok = ok and all(faults[k]["next1_lost_delimited"] == 0 for k in CLASSES)
    ok = ok and garbage["accepted"] <= 2e-5 * garbage["chunks"]
    return ok


def print_report(report):
    faults = report["faults"]
    total = sum(v["trials"] for v in faults.values())
    print("corrupted frames: %d (seed %d, %.0f s)" % (total, report["seed"], report["seconds"]))
    print("%-10s %9s %11s %12s %12s %18s" % ("fault", "trials", "undetected", "next1 lost",
                                             "next2 lost", "next1 lost, frame"))
    print("%-10s %9s %11s %12s %12s %18s" % ("", "", "", "", "", "still ended in 00"))
    for kind in CLASSES:
        r = faults[kind]
        print("%-10s %9d %11d %12d %12d %18d" % (kind, r["trials"], r["undetected"],
                                                 r["next1_lost"], r["next2_lost"],
                                                 r["next1_lost_delimited"]))
    g = report["garbage"]
    print("garbage chunks (8..61 random non-zero bytes + 0x00): %d, accepted %d (rate %.2e)" % (
        g["chunks"], g["accepted"], g["accepted"] / max(1, g["chunks"])))
    print("random byte stream: %d bytes, %d delimited chunks, accepted %d" % (
        g["stream_bytes"], g["stream_chunks"], g["stream_accepted"]))
    print("garbage with a well-formed trailer: %d chunks, CRC passed %d (rate %.2e, 2^-16 = "
          "1.53e-05), accepted after the header checks %d" % (
              g["shaped_chunks"], g["shaped_crc_passed"],
              g["shaped_crc_passed"] / max(1, g["shaped_chunks"]), g["shaped_accepted"]))
    shaped = g["shaped_stats"]
    print("  rejected after the CRC by: " + ", ".join(
        "%s %d" % (k, shaped[k]) for k in fr.RESULT_NAMES[2:] if shaped[k] and k != "crc"))
    counts = g["stats"]
    print("garbage rejects by kind: " + ", ".join(
        "%s %d" % (k, counts[k]) for k in fr.RESULT_NAMES[2:] if counts[k]))
    if report["classic"]:
        print("textbook COBS(header|payload|CRC-over-decoded) under the same bit errors:")
        for kind, r in report["classic"].items():
            print("  %-8s trials %8d undetected %d  past every check but the CRC and "
                  "beyond its guarantee: %d (expected undetected = that / 65536 = %.2f)" % (
                      kind, r["trials"], r["undetected"], r["crc_only"], r["crc_only"] / 65536))
    print("verdict:", "PASS" if verdict(report) else "FAIL")


if __name__ == "__main__":
    sys.exit(main())
