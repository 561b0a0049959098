"""A twin from command-line choices: course, seed, parameter file, loop
structure, a held wheel. One place, so `alex twin`, `alex peer` and the
alextwin:// URL build the same robot."""
import os

from shared.drive import config, identity
from shared.drive.brain import DriveBrain
from shared.drive.robot import Robot
from shared.errors import ConfigError

from host.sim.brain_slot import DEFAULT_BAUD, PythonBrain
from host.sim.courses import course_from_arg
from host.sim.eeprom_file import file_writer, load_eeprom
from host.sim.params import load_params
from host.sim.twin import Twin, check_step

TWIN_BUILD_ID = 0xA1E00002
WHEELS = ("left", "right")


def make_twin(course="flat", seed=0, params_path=None, structure=None, hold=None,
              build_id=TWIN_BUILD_ID, baud=DEFAULT_BAUD, trace=None, on_tick=None,
              eeprom=None, firmware=None, late="raise"):
    """eeprom: a file that holds the virtual Uno's EEPROM across runs
    (host/sim/eeprom_file.py); None: an erased one, for this run only.
    firmware: an AVR ELF to run in simavr as the brain
    (host/sim/avr/firmware_brain.py) instead of the Python one; late: what a
    late control tick of it is, "raise" (LateTickError) or "count"."""
    params = load_params(params_path)
    check_step(params, params_path or "the twin's defaults")
    if firmware is not None:
        if eeprom is not None:
            raise ConfigError("--eeprom is the Python brain's EEPROM file; the firmware's "
                              "EEPROM is simavr's, erased at each run")
        brain = _firmware_brain(firmware, structure, baud, late)
    else:
        brain = _python_brain(structure, build_id, baud, eeprom)
    twin = Twin(params, course_from_arg(course, seed), seed, brain, trace, on_tick)
    if hold is not None:
        if hold not in WHEELS:
            raise ConfigError("--hold must be left or right, got %r" % (hold,))
        twin.plant.hold_wheel(hold)
    return twin


def _python_brain(structure, build_id, baud, eeprom):
    settings = config.DriveSettings()
    if structure is not None:
        try:
            settings.loop_structure = config.structure_by_name(structure)
        except ValueError as error:
            raise ConfigError(str(error)) from None
    storage = None if eeprom is None else load_eeprom(eeprom)
    # Each twin's robot its own id (drawn at its first HELLO), as two boards are
    # two robots to a host that reconnects (shared/drive/identity.py).
    robot = Robot(DriveBrain(settings), build_id=build_id, storage=storage,
                  identity_seed=int.from_bytes(os.urandom(4), "little"))
    if eeprom is not None:
        robot.on_storage_write = file_writer(eeprom, robot.storage)
        if robot.robot_id != identity.NO_ROBOT_ID:   # this boot's count, kept
            robot.on_storage_write(identity.IDENTITY_ADDRESS,
                                   identity.encode(robot.robot_id, robot.boot_count))
    return PythonBrain(robot, baud=baud)


def _firmware_brain(elf, structure, baud, late):
    if structure is not None:
        raise ConfigError("--structure sets the Python brain's loops; the firmware's are "
                          "compiled in (firmware_arduino/alex/src/drive_config.h)")
    if baud != DEFAULT_BAUD:
        raise ConfigError("--baud %d: the firmware sets its own UART (115200, hal/uart.cpp)"
                          % baud)
    from host.sim.avr.firmware_brain import FirmwareBrain
    return FirmwareBrain(elf, late=late)
