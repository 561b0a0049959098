"""The static worst-case stack depth of an AVR ELF, from `avr-objdump -d`.

    python3 -m host.firmware.stack_depth [ELF]     (or `alex firmware size`)

A call-graph analysis over the disassembly:
  * a function is an ELF symbol with a size in .text (its internal labels,
    such as __udivmodsi4_loop, are inside it); a zero-size code symbol (the
    start-up's __init, _exit) runs to the next symbol;
  * its frame is every push in it, 2 B per `rcall .+0` (a 2-byte frame
    slot), what `in r28,SPL / in r29,SPH; sbiw r28,N (or subi/sbci) ...
    out SPL,r28` takes, and, under -mcall-prologues, what its jump into
    __prologue_saves__ + 2k pushes (18 - k registers) and allocates (the
    r27:r26 it loads first). Counting every push of the function, not only
    those on one path, bounds its depth from above;
  * edges: call and rcall (2 B of return address each); jmp, rjmp or a
    branch out of the function, and falling through into the next symbol,
    (no return address; the caller's frame is still counted, which can only
    over-estimate). A jump to __tablejump2__ is a switch's dispatch into its
    own function; __do_global_ctors' call to it is a call to each entry of
    the .ctors table;
  * roots: the reset vector (its path calls main, and the constructors first)
    and each interrupt vector that is not __bad_interrupt. An interrupt
    pushes 2 B of return address. The AVR clears I on entry, so one handler
    at a time sits on top of the deepest reset path: worst = deepest reset
    path + deepest handler.

What it cannot bound it refuses, with a StackDepthError that names it: any
other indirect call or jump (icall, eicall, ijmp, eijmp), recursion (a cycle
in the call graph), an interrupt handler that sets I again (sei: handlers
could then nest), or a write to SP the frame pattern does not explain.
"""
import re
import subprocess
import sys
from pathlib import Path

from host.firmware import build

RAM_BYTES = build.UNO_RAM_BYTES
VECTOR_COUNT = 26              # the ATmega328P's interrupt vectors, 4 B each
RETURN_ADDRESS_BYTES = 2       # a 16-bit PC: what call, rcall and an interrupt push
PROLOGUE_SAVES_REGISTERS = 18  # r2..r17, r28, r29
SPL, SPH = "0x3d", "0x3e"
# libgcc's helpers that the analysis models instead of following.
PROLOGUE_SAVES = "__prologue_saves__"
EPILOGUE_RESTORES = "__epilogue_restores__"
TABLEJUMP = "__tablejump2__"
GLOBAL_CTORS = "__do_global_ctors"
BAD_INTERRUPT = "__bad_interrupt"
ENDS = ("ret", "reti", "jmp", "rjmp", "ijmp", "eijmp")
INDIRECT = ("icall", "eicall", "ijmp", "eijmp")


class StackDepthError(build.FirmwareError):
    """The ELF holds something the static analysis cannot bound."""


def _run(tool, args, elf):
    path = build._tool(tool, "binutils-avr")
    try:
        result = subprocess.run([path] + args + [str(elf)], capture_output=True, text=True,
                                timeout=120)
    except subprocess.TimeoutExpired:
        raise StackDepthError("%s did not finish within 120 s" % tool) from None
    if result.returncode != 0:
        raise StackDepthError("%s cannot read %s: %s"
                              % (tool, elf, (result.stderr.strip().splitlines() or ["?"])[-1]))
    return result.stdout


class Function:
    def __init__(self, name, start, end):
        self.name, self.start, self.end = name, start, end
        self.instructions = []         # (address, mnemonic, operands)
        self.frame_bytes = 0
        self.edges = []                # (target address, bytes pushed by the edge)
        self.sets_interrupts = False


def _symbols(elf):
    """(address, size, name, objdump's flags) of each symbol in .text, from
    objdump -t: code, and the data kept in flash (flag O)."""
    symbols = []
    for line in _run("avr-objdump", ["-t", "-C"], elf).splitlines():
        match = re.match(r"^([0-9a-f]+) (.{7}) (\S+)\t([0-9a-f]+) (.+)$", line)
        if match and match.group(3) == ".text":
            name = re.sub(r"^\.hidden ", "", match.group(5))
            symbols.append((int(match.group(1), 16), int(match.group(4), 16), name,
                            match.group(2)))
    return symbols


def _instructions(elf):
    """{address: (mnemonic, operands)} from objdump -d, comments dropped, and
    {address: the instruction's bytes}."""
    found, raw = {}, {}
    for line in _run("avr-objdump", ["-d"], elf).splitlines():
        match = re.match(r"^\s*([0-9a-f]+):\t([0-9a-f ]+)\t(\S+)\s*([^;]*)", line)
        if match:
            address = int(match.group(1), 16)
            found[address] = (match.group(3), match.group(4).strip())
            raw[address] = bytes.fromhex(match.group(2))
    return found, raw


def _target(address, mnemonic, operands):
    """The absolute target of a call, jump or branch, or None."""
    last = operands.split(",")[-1].strip()
    relative = re.match(r"^\.([+-]\d+)$", last)
    if relative and (mnemonic in ("rjmp", "rcall") or mnemonic.startswith("br")):
        return address + 2 + int(relative.group(1))
    if mnemonic in ("jmp", "call") and re.match(r"^0x[0-9a-f]+$", last):
        return int(last, 16)
    return None


def _functions(symbols, code, text_end):
    """Each function's address range; a zero-size symbol outside every sized
    one runs to the next symbol. Of several names at one address the FUNC,
    then the global, is kept."""
    all_symbols = symbols
    boundaries = sorted({a for a, _, _, _ in symbols if a < text_end} | {text_end})
    symbols = [s for s in symbols if "O" not in s[3] and s[0] < text_end]
    sized = [(a, a + s) for a, s, _, _ in symbols if s]
    starts = {}
    for address, size, name, flags in sorted(symbols, key=lambda s: (
            s[0], "F" not in s[3], "g" not in s[3], s[2])):
        inside = any(lo < address < hi or (lo == address and not size and hi > lo)
                     for lo, hi in sized)
        if address in starts or (inside and not size):
            continue
        starts[address] = (name, size)
    # Code under no symbol (the start-up's .init9, `call main`, follows
    # __do_global_ctors' 22 B) runs from where it starts to the next symbol.
    covered = sorted((a, a + size if size else min(b for b in boundaries if b > a))
                     for a, (_, size) in starts.items())
    objects = [(a, a + s) for a, s, _, f in all_symbols if "O" in f]
    for address in sorted(code):
        if not any(lo <= address < hi for lo, hi in covered + objects):
            owner = max((lo for lo, _ in covered if lo < address), default=None)
            name = starts[owner][0] if owner is not None else "text"
            starts[address] = ("%s+0x%x" % (name, address - (owner or 0)), 0)
            covered.append((address, min(b for b in boundaries if b > address)))
    functions = {}
    for address, (name, size) in starts.items():
        end = address + size if size else min(b for b in boundaries if b > address)
        function = Function(name, address, end)
        function.instructions = [(a,) + code[a] for a in sorted(code) if address <= a < end]
        functions[address] = function
    return functions


def _ctors(raw, symbols):
    """The constructors' addresses: the words between __ctors_start and
    __ctors_end (word addresses, little-endian)."""
    where = {name: address for address, _, name, _ in symbols}
    if "__ctors_start" not in where:
        return []
    data = b"".join(raw[a] for a in sorted(raw)
                    if where["__ctors_start"] <= a < where["__ctors_end"])
    return [2 * (data[i] | data[i + 1] << 8) for i in range(0, len(data) - 1, 2)]


# Instructions whose first operand is not a register they write.
NOT_WRITING_FIRST = ("push", "cp", "cpc", "cpi", "cpse", "tst", "sbrc", "sbrs", "out", "st",
                     "std", "sts", "sbic", "sbis", "sbi", "cbi")


def _analyse(function, by_name, ctor_addresses):
    """Frame bytes and edges of one function, from its instructions."""
    # What Y holds, as the frame pattern computes SP's new value in it: SP
    # plus y_offset after `in r28,SPL`, a constant after ldi (the start-up's
    # stack pointer), else None (unknown: SP must not be written from it).
    y_offset, y_constant = None, False
    last_ldi = {}
    rcall_slots = pushes = allocated = 0
    for address, mnemonic, operands in function.instructions:
        target = _target(address, mnemonic, operands)
        regs = [o.strip() for o in operands.split(",")]
        if mnemonic == "push":
            pushes += 1
        elif mnemonic == "sei":
            function.sets_interrupts = True
        elif mnemonic in INDIRECT:
            raise StackDepthError("indirect %s in %s at 0x%x: the analysis cannot bound it"
                                  % (mnemonic, function.name, address))
        if mnemonic == "ldi" and regs[0] in ("r26", "r27"):
            last_ldi[regs[0]] = int(regs[1], 0)
        if mnemonic == "out" and regs[0] in (SPL, SPH):
            if regs[1] not in ("r28", "r29") or (y_offset is None and not y_constant):
                raise StackDepthError("%s writes SP at 0x%x from a value the analysis cannot "
                                      "follow" % (function.name, address))
            if regs[0] == SPL:
                if y_offset is not None:
                    allocated += max(0, -y_offset)
                y_offset, y_constant = 0, False       # Y is the frame pointer: SP + 0
        elif mnemonic == "in" and regs == ["r28", SPL]:
            y_offset, y_constant = 0, False
        elif mnemonic == "in" and regs == ["r29", SPH]:
            pass
        elif mnemonic == "ldi" and regs[0] in ("r28", "r29"):
            y_offset, y_constant = None, True
        elif mnemonic in ("sbiw", "adiw") and regs[0] == "r28" and y_offset is not None:
            y_offset += int(regs[1], 0) * (-1 if mnemonic == "sbiw" else 1)
        elif mnemonic in ("subi", "sbci") and regs[0] in ("r28", "r29") and y_offset is not None:
            y_offset -= int(regs[1], 0) << (0 if regs[0] == "r28" else 8)
            if regs[0] == "r29":          # subi/sbci of a negative is an add: mod 2^16
                y_offset = (y_offset + 0x8000) % 0x10000 - 0x8000
        elif regs[0] in ("r28", "r29") and mnemonic not in NOT_WRITING_FIRST:
            y_offset, y_constant = None, False
        if target is None:
            continue
        if mnemonic == "rcall" and target == address + 2:
            rcall_slots += 1                  # rcall .+0: a 2-byte frame slot
            continue
        if function.start <= target < function.end and mnemonic not in ("call", "rcall"):
            continue                          # a jump or branch inside the function
        name = _name_at(by_name, target)
        if name == PROLOGUE_SAVES:
            skipped = (target - by_name[PROLOGUE_SAVES].start) // 2
            if "r26" not in last_ldi or "r27" not in last_ldi:
                raise StackDepthError("%s enters %s without its frame size in r27:r26"
                                      % (function.name, PROLOGUE_SAVES))
            pushes += PROLOGUE_SAVES_REGISTERS - skipped
            allocated += last_ldi["r26"] | last_ldi["r27"] << 8
        elif name == EPILOGUE_RESTORES:
            continue
        elif name == TABLEJUMP and mnemonic in ("jmp", "rjmp"):
            continue                          # a switch: into its own function's cases
        elif name == TABLEJUMP:
            if function.name != GLOBAL_CTORS:
                raise StackDepthError("indirect call through %s in %s at 0x%x: the analysis "
                                      "cannot bound it" % (TABLEJUMP, function.name, address))
            function.edges += [(ctor, RETURN_ADDRESS_BYTES) for ctor in ctor_addresses]
        else:
            pushed = RETURN_ADDRESS_BYTES if mnemonic in ("call", "rcall") else 0
            function.edges.append((target, pushed))
    if function.instructions and function.instructions[-1][1] not in ENDS:
        function.edges.append((function.end, 0))     # falls through into the next symbol
    function.frame_bytes = pushes + RETURN_ADDRESS_BYTES * rcall_slots + allocated


def _name_at(by_name, address):
    for name, function in by_name.items():
        if function.start <= address < function.end:
            return name
    return None


class Analysis:
    """The call graph of one ELF and the deepest path from each root."""

    def __init__(self, elf):
        self.elf = Path(elf)
        if not self.elf.is_file():
            raise build.FirmwareError("no ELF at %s: run `alex firmware build` first" % elf)
        symbols = _symbols(self.elf)
        code, raw = _instructions(self.elf)
        text_end = max(code) + 2 if code else 0
        self.functions = _functions(symbols, code, text_end)
        by_name = {f.name: f for f in self.functions.values()}
        ctors = _ctors(raw, symbols)
        self.vectors = []
        for index in range(VECTOR_COUNT):
            mnemonic, operands = code.get(4 * index, ("?", ""))
            target = _target(4 * index, mnemonic, operands)
            if mnemonic not in ("jmp", "rjmp") or target not in self.functions:
                raise StackDepthError("vector %d at 0x%x is not a jump to a function: %s %s"
                                      % (index, 4 * index, mnemonic, operands))
            self.vectors.append(target)
        self.reset = self.vectors[0]
        self.handlers = sorted({a for a in self.vectors[1:]
                                if self.functions[a].name != BAD_INTERRUPT})
        self._analysed = set()
        self._depth = {}
        for root in [self.reset] + self.handlers:
            below = self.below(root, by_name, ctors)
            if root != self.reset:
                setting = [self.functions[a].name for a in sorted(below)
                           if self.functions[a].sets_interrupts]
                if setting:
                    raise StackDepthError("%s sets I (sei) under interrupt handler %s: nested "
                                          "interrupts are not bounded"
                                          % (setting[0], self.functions[root].name))

    def below(self, root, by_name, ctors):
        """The functions reachable from root, each analysed once."""
        seen, todo = set(), [root]
        while todo:
            address = todo.pop()
            if address in seen:
                continue
            if address not in self.functions:
                raise StackDepthError("a call or jump to 0x%x, which starts no function" % address)
            seen.add(address)
            function = self.functions[address]
            if address not in self._analysed:
                _analyse(function, by_name, ctors)
                self._analysed.add(address)
            todo += [target for target, _ in function.edges]
        return seen

    def depth(self, address, path=()):
        """(worst bytes from entering the function, the path as names)."""
        if address in path:
            cycle = [self.functions[a].name for a in path[path.index(address):] + (address,)]
            raise StackDepthError("recursion: %s: the analysis cannot bound it"
                                  % " -> ".join(cycle))
        if address not in self._depth:
            function = self.functions[address]
            best, best_path = 0, ()
            for target, pushed in function.edges:
                below, below_path = self.depth(target, path + (address,))
                if pushed + below > best:
                    best, best_path = pushed + below, below_path
            self._depth[address] = (function.frame_bytes + best, (function.name,) + best_path)
        return self._depth[address]

    def report(self, static_ram_bytes=None, ram_bytes=RAM_BYTES):
        """The deepest reset path, the deepest handler (with the 2 B the
        interrupt pushes), their sum, and the headroom left by static RAM."""
        main_bytes, main_path = self.depth(self.reset)
        isr_bytes, isr_path = 0, ()
        for address in self.handlers:
            below, path = self.depth(address)
            if RETURN_ADDRESS_BYTES + below > isr_bytes:
                isr_bytes, isr_path = RETURN_ADDRESS_BYTES + below, path
        frames = {f.name: f.frame_bytes for f in self.functions.values()}
        out = {"elf": str(self.elf), "reset_path_bytes": main_bytes, "reset_path": list(main_path),
               "reset_frames_bytes": [frames[name] for name in main_path],
               "interrupt_bytes": isr_bytes, "interrupt_path": list(isr_path),
               "interrupt_frames_bytes": [frames[name] for name in isr_path],
               "worst_bytes": main_bytes + isr_bytes}
        if static_ram_bytes is not None:
            out["headroom_bytes"] = ram_bytes - static_ram_bytes - out["worst_bytes"]
        return out


def stack_report(elf=build.ELF, static_ram_bytes=None):
    return Analysis(elf).report(static_ram_bytes)


def stack_line(report):
    """The line of `alex firmware size`: the worst case, and the headroom when
    the report has it; or why the stack is not bounded."""
    if "error" in report:
        return "stack: not bounded: %s" % report["error"]
    line = "stack: worst %d B" % report["worst_bytes"]
    if "headroom_bytes" in report:
        line += ", headroom %d B" % report["headroom_bytes"]
    return line + " (reset path %d B + interrupt %d B)" % (report["reset_path_bytes"],
                                                         report["interrupt_bytes"])


def bounded_or_error(elf, static_ram_bytes):
    """stack_report, or {"error": why} when the analysis refuses: what
    `alex firmware size` shows either way."""
    try:
        return stack_report(elf, static_ram_bytes)
    except StackDepthError as error:
        return {"error": str(error)}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    elf = argv[0] if argv else build.ELF
    try:
        report = stack_report(elf, build.elf_sizes(elf)["ram"])
    except build.FirmwareError as error:
        print("stack_depth: error: %s" % error, file=sys.stderr)
        return 2
    print(stack_line(report))
    for kind in ("reset", "interrupt"):
        print("%s path (each function's frame; 2 B of return address per call):" % kind)
        for name, frame_bytes in zip(report[kind + "_path"], report[kind + "_frames_bytes"]):
            print("  %4d B  %s" % (frame_bytes, name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
