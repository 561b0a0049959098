"""`alex fuzzy ...`: evaluate, export and draw fuzzy systems.

    alex fuzzy eval [--builtin NAME | --fis FILE] [--arith float|fixed]
                    [--defuzz exact|discrete] [--points N]
        JSON lines in ({"E": 0.5, "EC": -1.2}), one JSON line out per input.
    alex fuzzy export --builtin NAME --format fis
    alex fuzzy surface [--out DIR] [--builtin NAME | --fis FILE] [--steps N]
"""
import json
import math
import sys
from pathlib import Path

from device.files import read_small_file
from host import stdin_text
from shared.errors import AlexError
from shared.fuzzy.engine_fixed import MAX_DISCRETE_POINTS, FixedEngine
from shared.fuzzy.fis import read_fis, write_fis
from shared.fuzzy.system import DEFAULT_POINTS, DEFUZZ_DISCRETE, DEFUZZ_EXACT
from shared.fuzzy_pid_rules import BUILTIN_NAME, build_seed_system

BUILTINS = {BUILTIN_NAME: build_seed_system}
MAX_POINTS = 10001          # the discrete centroid's cost grows with N: beyond this, use exact
MAX_STEPS = 401
MAX_FIS_BYTES = 1 << 20     # a .fis of hundreds of rules is tens of kB


def register(subparsers):
    fuzzy = subparsers.add_parser("fuzzy", help="evaluate, export and plot fuzzy systems")
    commands = fuzzy.add_subparsers(dest="fuzzy_command", metavar="SUBCOMMAND")

    def add_source(parser):
        group = parser.add_mutually_exclusive_group()
        group.add_argument("--builtin", choices=sorted(BUILTINS),
                           help=f"a built-in system (default {BUILTIN_NAME})")
        group.add_argument("--fis", metavar="FILE", help="a MATLAB .fis file (Mamdani subset)")

    ev = commands.add_parser("eval", help="JSON lines of inputs on stdin -> JSON lines of outputs")
    add_source(ev)
    ev.add_argument("--arith", choices=("float", "fixed"), default="float")
    ev.add_argument("--defuzz", choices=(DEFUZZ_EXACT, DEFUZZ_DISCRETE), default=DEFUZZ_EXACT)
    ev.add_argument("--points", type=int, default=DEFAULT_POINTS,
                    help="points of the discrete centroid (default 101, as MATLAB)")
    ev.set_defaults(func=cmd_eval)

    ex = commands.add_parser("export", help="print a system as a .fis file")
    add_source(ex)
    ex.add_argument("--format", choices=("fis",), default="fis")
    ex.set_defaults(func=cmd_export)

    su = commands.add_parser("surface", help="the rule surfaces: terminal tables and PNGs")
    add_source(su)
    su.add_argument("--out", metavar="DIR", help="also write one PNG per output here")
    su.add_argument("--steps", type=int, default=13, help="grid points per axis in the table")
    su.set_defaults(func=cmd_surface)
    fuzzy.set_defaults(func=lambda args: fuzzy.print_help(sys.stderr) or 2)


def load_system(args):
    if getattr(args, "fis", None):
        path = Path(args.fis)
        try:
            text = read_small_file(str(path), ".fis file", MAX_FIS_BYTES).decode("utf-8")
        except UnicodeDecodeError:
            raise AlexError(f"{path} is not a text file: a .fis file is MATLAB's plain-text "
                            f"format")
        except OSError as error:
            raise AlexError(f"cannot read {path}: {error.strerror or error}")
        return read_fis(text, str(path))
    return BUILTINS[args.builtin or BUILTIN_NAME]()


def cmd_eval(args):
    system = load_system(args)
    if not 2 <= args.points <= MAX_POINTS:
        raise AlexError(f"--points must be 2..{MAX_POINTS}, got {args.points}")
    if args.arith == "fixed":
        if args.defuzz == DEFUZZ_DISCRETE and args.points > MAX_DISCRETE_POINTS:
            raise AlexError(f"--arith fixed takes at most {MAX_DISCRETE_POINTS} --points")
        engine = FixedEngine(system, args.defuzz, args.points)

        def evaluate(values):
            return engine.evaluate(values)
    else:
        def evaluate(values):
            return system.evaluate(values, args.defuzz, args.points)

    names = [v.name for v in system.inputs]
    out = sys.stdout
    for line_no, line in stdin_text.lines():
        if not line.strip():
            continue
        values = parse_input_line(line, line_no, names)
        outputs = evaluate(values)
        try:   # JSON has no Infinity or NaN: never print one as if it were JSON
            text = json.dumps({v.name: y for v, y in zip(system.outputs, outputs)},
                              allow_nan=False)
        except ValueError:
            raise AlexError(f"stdin line {line_no}: the result {outputs} is not a finite "
                            f"number, which JSON cannot carry; check the system's ranges")
        out.write(text + "\n")
        out.flush()
    return 0


def parse_input_line(line, line_no, names):
    try:
        record = json.loads(line)
    except ValueError as error:
        raise AlexError(f"stdin line {line_no}: not JSON ({getattr(error, 'msg', error)}); "
                        f"expected e.g. {json.dumps({n: 0.0 for n in names})}")
    except RecursionError:
        raise AlexError(f"stdin line {line_no}: nested too deeply to be an input line")
    if not isinstance(record, dict):
        raise AlexError(f"stdin line {line_no}: expected a JSON object with keys "
                        f"{', '.join(names)}")
    values = []
    for name in names:
        if name not in record:
            raise AlexError(f"stdin line {line_no}: missing input '{name}' "
                            f"(the system's inputs are {', '.join(names)})")
        value = record[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not _finite(value):
            raise AlexError(f"stdin line {line_no}: input '{name}' must be a finite number, "
                            f"got {json.dumps(value)}")
        values.append(float(value))
    unknown = sorted(set(record) - set(names))
    if unknown:
        raise AlexError(f"stdin line {line_no}: unknown input(s) {', '.join(unknown)} "
                        f"(the system's inputs are {', '.join(names)})")
    return values


def _finite(value):
    try:
        return math.isfinite(value)
    except OverflowError:           # an int too large for a float
        return False


def cmd_export(args):
    sys.stdout.write(write_fis(load_system(args)))
    return 0


def surface_grid(system, output_index, steps):
    x_var, y_var = system.inputs[0], system.inputs[1]
    xs = [x_var.low + i * (x_var.high - x_var.low) / (steps - 1) for i in range(steps)]
    ys = [y_var.low + i * (y_var.high - y_var.low) / (steps - 1) for i in range(steps)]
    table = [[system.evaluate([x, y])[output_index] for y in ys] for x in xs]
    return xs, ys, table


def cmd_surface(args):
    system = load_system(args)
    if len(system.inputs) != 2:
        raise AlexError(f"a surface needs a system of 2 inputs; '{system.name}' has "
                        f"{len(system.inputs)}")
    if not 2 <= args.steps <= MAX_STEPS:
        raise AlexError(f"--steps must be 2..{MAX_STEPS}, got {args.steps}")
    if args.out:
        _check_out_dir(Path(args.out))      # before the tables: a mistake costs nothing
    x_name, y_name = system.inputs[0].name, system.inputs[1].name
    for j, var in enumerate(system.outputs):
        xs, ys, table = surface_grid(system, j, args.steps)
        print(f"{var.name}({x_name}, {y_name})  rows {x_name}, columns {y_name}, "
              f"exact centroid")
        corner = f"{x_name} \\ {y_name}"
        print(f"{corner:>8} " + " ".join(f"{y:6.2f}" for y in ys))
        for x, row in zip(xs, table):
            print(f"{x:8.2f} " + " ".join(f"{v + 0.0:6.2f}" for v in row))
        print()
    if args.out:
        written = write_surface_pngs(system, Path(args.out))
        for path in written:
            print(f"wrote {path}")
    return 0


def _check_out_dir(out_dir):
    if out_dir.exists() and not out_dir.is_dir():
        raise AlexError(f"--out {out_dir} is a file, not a directory: give a directory for the "
                        f"PNGs (it is made if missing)")


def write_surface_pngs(system, out_dir, steps=61):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise AlexError("the PNG surfaces need matplotlib: pip install -e '.[plot]' "
                        "(the tables above need nothing)")
    _check_out_dir(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise AlexError(f"cannot make the directory {out_dir} for --out: "
                        f"{error.strerror or error}") from None
    written = []
    x_name, y_name = system.inputs[0].name, system.inputs[1].name
    for j, var in enumerate(system.outputs):
        xs, ys, table = surface_grid(system, j, steps)
        grid_x = [[x for _ in ys] for x in xs]
        grid_y = [list(ys) for _ in xs]
        fig = plt.figure(figsize=(6.4, 4.8))
        ax = fig.add_subplot(projection="3d")
        ax.plot_surface(_array(grid_y), _array(grid_x), _array(table), cmap="viridis",
                        linewidth=0, antialiased=True)
        ax.set_xlabel(y_name)
        ax.set_ylabel(x_name)
        ax.set_zlabel(var.name)
        ax.set_title(f"{system.name}: {x_name} - {y_name} - {var.name} rules")
        path = out_dir / f"{_file_safe(system.name)}-{_file_safe(var.name)}.png"
        try:
            if path.is_dir():
                raise IsADirectoryError(21, "it is a directory")
            fig.savefig(path, dpi=100)
        except OSError as error:
            raise AlexError(f"cannot write {path}: {error.strerror or error}; remove what is "
                            f"in the way or choose another --out") from None
        finally:
            plt.close(fig)
        written.append(path)
    return written


def _file_safe(name):
    """A .fis name as a file name that stays inside --out."""
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
    return safe or "fis"


def _array(rows):
    import numpy
    return numpy.array(rows, dtype=float)

