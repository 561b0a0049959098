"""Power lost during SAVE (issue 18 §6), on the real sketch ELF in simavr
(host/sim/avr/uno_sim.py) with EEPROM writes that last as on the part
(3.4 ms a byte: EEPE held set, so the firmware's busy-wait is real):
  * over an existing valid image, a SAVE is cut by a reset at hundreds of
    distinct cycles spread over its whole write (evenly, and around every
    byte write: just before it, just after it starts, just before it ends),
    and the byte in flight is left as the new value, the old one, 0x00 or a
    random byte, as a power loss may leave it. After each, the board boots on
    exactly the old settings or exactly the new ones (GET_GAINS, GET_PARAMS,
    STATUS.settings LOADED), never the defaults, never a mix, and on the slot
    that shared/drive/settings_image.load() picks from the same EEPROM bytes;
  * the scenarios: a board of an earlier build (its single image at
    IMAGE_ADDRESS, read as slot 0, generation 0); two slots in use whose
    generations wrap around (255 newest, 254 the older image, which SAVE
    overwrites and which must never come back); and a slot that an earlier
    cut SAVE left whole but with its seal as garbage, newer than the other
    (SAVE must not touch that byte before its last write);
  * the firmware's SAVEs leave the EEPROM byte for byte as the Python robot's
    (shared/drive/robot.py) for the same SAVE sequence, and a SAVE of
    unchanged settings writes no byte.
Skips with one line on a laptop without simavr or avr-gcc; fails under CI=true.
"""
import random
import struct
import subprocess

import pytest

from conftest import REPO_ROOT, require_simavr, require_tool
from shared.drive import config
from shared.drive import identity
from shared.drive import settings_image as si
from shared.drive.robot import Robot
from shared.protocol import frame as fr
from shared.protocol import messages as m

BOOT_LIMIT_MS = 200
TORN_VALUES = ("new", "old", "zero", "random")


@pytest.fixture(scope="module")
def elf(tmp_path_factory):
    require_simavr()
    require_tool("avr-g++", "apt-get install gcc-avr avr-libc")
    require_tool("make", "apt-get install make")
    objdir = tmp_path_factory.mktemp("save_torn")
    result = subprocess.run(["make", "-C", str(REPO_ROOT / "firmware_arduino"),
                             "OBJDIR=%s" % objdir], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    return objdir / "alex.elf"


@pytest.fixture(scope="module")
def UnoSim():
    from host.sim.avr.uno_sim import UnoSim as harness
    return harness


class Board:
    """The sketch in simavr, EEPROM writes timed as on the part, and a link."""

    def __init__(self, harness, elf, eeprom):
        self.sim = harness(elf)
        self.sim.set_eeprom_write_cycles()
        self.sim.eeprom_write(0, eeprom)
        self.decoder = fr.FrameDecoder()
        self.seq = 0
        self.replies = []

    def close(self):
        self.sim.close()

    def send(self, name, *values):
        spec = m.BY_NAME[name]
        self.seq = (self.seq + 1) & 0xFF
        payload = struct.pack(spec.layout, *values)
        self.sim.uart_send(b"\x00" + fr.encode_frame(m.COMMAND, self.seq, spec.msg_id, payload))

    def pump(self, ms):
        self.sim.run_ms(ms)
        self._take()

    def _take(self):
        for byte in self.sim.uart_receive():
            if self.decoder.feed_byte(byte) == fr.FRAME and self.decoder.kind == m.REPLY:
                self.replies.append((self.decoder.seq, self.decoder.msg_id,
                                     bytes(self.decoder.payload)))

    def ask(self, name, *values, reply=None, ms=100):
        """The reply, within ms of simulated time (a blank board's first
        HELLO writes its 8-byte identity record first: ~27 ms of EEPROM)."""
        self.send(name, *values)
        for _ in range(0, ms, 5):
            self.pump(5)
            for seq, msg_id, payload in reversed(self.replies):
                if seq == self.seq:
                    spec = m.BY_ID[msg_id]
                    assert reply is None or spec.name == reply, (name, spec.name, payload)
                    return spec.unpack(payload)
        raise AssertionError("no reply to %s within %d ms" % (name, ms))

    def boot(self):
        """From a reset: set-up (D8 high), then HELLO."""
        for _ in range(BOOT_LIMIT_MS):
            if self.sim.pin("D8"):
                break
            self.sim.run_ms(1)
        assert self.sim.pin("D8"), "set-up did not finish"
        self.sim.uart_receive()
        self.decoder = fr.FrameDecoder()
        self.pump(2)
        self.ask("HELLO", 1, reply="VERSION")

    def settings(self):
        """(gains, params, STATUS.settings) the board runs on."""
        gains = self.ask("GET_GAINS", reply="GAINS")
        params = self.ask("GET_PARAMS", reply="PARAMS")
        status = self.ask("GET_STATUS", reply="STATUS")
        return tuple(gains), tuple(params), status[-1]

    def reset(self):
        self.sim.reset()
        self.sim.uart_discard()


def without_identity(eeprom):
    """The EEPROM but its identity record (shared/drive/identity.py: the id
    each robot draws from its own seed, the boot counted at each power-on),
    which SAVE does not touch."""
    out = bytearray(eeprom)
    out[identity.IDENTITY_ADDRESS:identity.IDENTITY_ADDRESS + identity.IDENTITY_BYTES] = \
        b"\xff" * identity.IDENTITY_BYTES
    return bytes(out)


def wire(gains, params):
    return tuple(gains.to_wire()), tuple(params.to_wire())


def settings_pair(rng):
    """Gains and parameters in range that the integer path takes."""
    gains = list(config.DEFAULT_GAINS.to_wire())
    params = list(config.DEFAULT_PARAMS.to_wire())
    for i, (name, code, low, high) in enumerate(m.BY_NAME["SET_GAINS"].fields):
        gains[i] = max(low, min(high, gains[i] + rng.randint(-3, 3) * 65536 // 8))
    params[4] = rng.randint(0, 80)    # pwm_deadband
    return config.Gains.from_wire(tuple(gains)), config.DriveParams.from_wire(tuple(params))


def scenarios():
    rng = random.Random(186)
    older, old, new = settings_pair(rng), settings_pair(rng), settings_pair(rng)
    legacy = si.blank_eeprom()
    si.write_image(legacy, si.encode(*old))          # an earlier build's single image
    wrapped = si.blank_eeprom()
    si.write_slot(wrapped, 0, si.encode(*older), 254)
    si.write_slot(wrapped, 1, si.encode(*old), 255)  # newest; SAVE writes slot 0, generation 0
    garbage = si.blank_eeprom()
    si.write_slot(garbage, 0, si.encode(*old), 7)
    cut = bytearray(si.encode(*older))
    cut[0] = 0x13                                     # a cut SAVE's seal, left as garbage
    si.write_slot(garbage, 1, bytes(cut), 8)          # over a whole, newer image
    return [("single image of an earlier build", legacy, old, new, 420),
            ("two slots, generations 254/255", wrapped, old, new, 300),
            ("a whole newer image unsealed by garbage", garbage, old, new, 150)]


def reference(harness, elf, eeprom, new):
    """A SAVE of new that runs to its end: the cycles of its byte writes from
    the SAVE's send, and the settings the board reports before and after."""
    board = Board(harness, elf, eeprom)
    try:
        board.boot()
        before = board.settings()
        board.ask("SET_GAINS", *new[0].to_wire(), reply="ACK")
        board.ask("SET_PARAMS", *new[1].to_wire(), reply="ACK")
        board.sim.eeprom_writes()
        start = board.sim.target_cycle
        board.send("SAVE")
        board.pump(400)
        assert board.replies[-1][1] == m.BY_NAME["ACK"].msg_id
        writes = [(cycle - start, address, old, value)
                  for cycle, address, old, value in board.sim.eeprom_writes()]
        board.reset()
        board.boot()
        after = board.settings()
        saved = board.sim.eeprom_read()
    finally:
        board.close()
    return writes, before, after, saved


def reset_points(writes, write_cycles, count):
    """count distinct offsets from the SAVE's send: evenly over the whole
    write, at each byte write's edges, and over the seal's write and after."""
    end = writes[-1][0] + write_cycles
    points = set()
    for cycle, *_ in writes:
        points.update((cycle - 1, cycle + 1, cycle + write_cycles // 2, cycle + write_cycles - 2))
    seal = writes[-1][0]          # and densely over the seal's write and after it
    points.update(range(seal + 97, seal + 2 * write_cycles, 2 * write_cycles // 40))
    step = max(1, end // max(1, count - len(points)))
    points.update(range(step // 3, end, step))
    return sorted(points)


@pytest.mark.parametrize("index", [0, 1, 2])
def test_a_save_cut_at_any_point_boots_on_the_old_or_the_new_settings(elf, UnoSim, index):
    from host.sim.avr.uno_sim import EEPROM_WRITE_CYCLES
    name, eeprom, old, new, count = scenarios()[index]
    writes, before, after, saved = reference(UnoSim, elf, eeprom, new)
    assert before == wire(*old) + (m.SETTINGS_LOADED,), name
    assert after == wire(*new) + (m.SETTINGS_LOADED,), name
    # The firmware wrote what the Python rule writes, byte for byte.
    python = bytearray(eeprom)
    expected = si.byte_writes(python, si.save_writes(python, si.encode(*new)))
    assert [(a, v) for _, a, _, v in writes] == expected, name
    si.save(python, si.encode(*new))
    assert without_identity(saved) == without_identity(python)
    # the seal last, and first only if it held the magic (else it is not touched before)
    seal = writes[-1][1]
    assert seal in si.SLOT_ADDRESSES and writes[-1][3] == si.MAGIC[0]
    sealed = eeprom[seal] == si.MAGIC[0]
    assert [a for _, a, _, _ in writes].count(seal) == (2 if sealed else 1), name
    assert (writes[0][1] == seal) == sealed
    points = reset_points(writes, EEPROM_WRITE_CYCLES, count)
    assert len(points) >= count
    rng = random.Random(index)
    outcomes = {"old": 0, "new": 0}
    torn_kinds = set()
    torn_states = 0      # resets that left the EEPROM neither as before nor as after
    for k, offset in enumerate(points):
        board = Board(UnoSim, elf, eeprom)
        try:
            board.boot()
            board.ask("SET_GAINS", *new[0].to_wire(), reply="ACK")
            board.ask("SET_PARAMS", *new[1].to_wire(), reply="ACK")
            board.sim.eeprom_writes()
            start = board.sim.target_cycle
            board.send("SAVE")
            board.sim.run_until(start + offset)
            cut = board.sim.cycle
            done = board.sim.eeprom_writes()
            board.reset()
            if done and cut - done[-1][0] < EEPROM_WRITE_CYCLES:   # a byte in flight
                kind = TORN_VALUES[k % len(TORN_VALUES)]
                _, address, old_value, new_value = done[-1]
                value = {"new": new_value, "old": old_value, "zero": 0,
                         "random": rng.randrange(256)}[kind]
                board.sim.eeprom_write(address, [value])
                torn_kinds.add(kind)
            storage = bytearray(board.sim.eeprom_read())
            torn_states += storage not in (eeprom, saved)
            gains, params, slot, check = si.load(storage)
            board.boot()
            got = board.settings()
        finally:
            board.close()
        where = "%s: reset %d cycles after SAVE was sent, %d byte writes begun" % (
            name, offset, len(done))
        assert got[2] == m.SETTINGS_LOADED, where
        assert got[:2] in (wire(*old), wire(*new)), where          # never defaults, never a mix
        assert check == si.IMAGE_OK and got[:2] == wire(gains, params), where  # Python's choice
        outcomes["old" if got[:2] == wire(*old) else "new"] += 1
    print("\n%s: %d reset points over %d byte writes (%d cycles), %d of them leaving a "
          "half-written slot: %d booted on the old settings, %d on the new"
          % (name, len(points), len(writes), writes[-1][0] + EEPROM_WRITE_CYCLES, torn_states,
             outcomes["old"], outcomes["new"]))
    assert outcomes["old"] > count // 4 and outcomes["new"] > 20, outcomes
    assert torn_states > len(points) // 2, torn_states   # the resets did tear the write
    assert torn_kinds == set(TORN_VALUES)


def test_the_firmware_saves_leave_the_python_robots_eeprom(elf, UnoSim):
    """A sequence of SAVEs (changed settings, unchanged, changed again, over
    a blank EEPROM): the two ports' EEPROMs are equal after each."""
    rng = random.Random(7)
    robot = Robot()
    board = Board(UnoSim, elf, si.blank_eeprom())
    try:
        board.boot()
        sequence = [0]

        def python(name, values=()):
            sequence[0] = (sequence[0] + 1) & 0xFF
            spec = m.BY_NAME[name]
            frame = fr.encode_frame(m.COMMAND, sequence[0], spec.msg_id,
                                    struct.pack(spec.layout, *values))
            assert robot.receive(b"\x00" + frame, 0)

        python("HELLO", (1,))
        written = []
        for step in range(7):
            if step not in (2, 5):               # 2 and 5: SAVE again, unchanged
                gains, params = settings_pair(rng)
                for name, values in (("SET_GAINS", gains.to_wire()),
                                     ("SET_PARAMS", params.to_wire())):
                    board.ask(name, *values, reply="ACK")
                    python(name, values)
            board.sim.eeprom_writes()
            board.ask("SAVE", reply="ACK", ms=400)
            python("SAVE")
            written.append(len(board.sim.eeprom_writes()))
            assert without_identity(board.sim.eeprom_read()) == without_identity(robot.storage), \
                step
        assert written[2] == written[5] == 0, written
        print("\nbyte writes per SAVE: %s" % written)
        board.reset()
        board.boot()
        assert board.settings()[:2] == wire(robot.brain.gains, robot.brain.params)
    finally:
        board.close()
