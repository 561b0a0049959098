"""Replays fixed-engine golden vectors. MicroPython-compatible on purpose:
CPython's tests import it and the micropython binary runs the same code."""
import gc


def replay(engines, cases):
    """(cases checked, mismatches) over every engine of `engines` (name -> engine)."""
    checked = 0
    mismatches = 0
    for name in engines:
        engine = engines[name]
        out = [0] * engine.n_outputs
        for case in cases:
            engine.evaluate_u(case["in_u"], out)
            checked += 1
            if out != case[name]:
                mismatches += 1
                print("MISMATCH", name, case["in_u"], out, case[name])
    return checked, mismatches


def allocated(engine, cases):
    """Bytes allocated by evaluate_u over every case, after one warm-up pass."""
    out = [0] * engine.n_outputs
    for case in cases:
        engine.evaluate_u(case["in_u"], out)
    gc.collect()
    before = gc.mem_alloc() if hasattr(gc, "mem_alloc") else 0
    for case in cases:
        engine.evaluate_u(case["in_u"], out)
    return (gc.mem_alloc() if hasattr(gc, "mem_alloc") else 0) - before
