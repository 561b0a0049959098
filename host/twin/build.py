"""A twin from command-line choices: course, seed, parameter file, loop
structure, a held wheel. One place, so `alex twin`, `alex peer` and the
alextwin:// URL build the same robot."""
from shared.drive import config
from shared.drive.brain import DriveBrain
from shared.drive.robot import Robot
from shared.errors import ConfigError

from host.twin.brain_slot import DEFAULT_BAUD, PythonBrain
from host.twin.courses import course_from_arg
from host.twin.params import load_params
from host.twin.twin import Twin

TWIN_BUILD_ID = 0xA1E00002
WHEELS = ("left", "right")


def make_twin(course="flat", seed=0, params_path=None, structure=None, hold=None,
              build_id=TWIN_BUILD_ID, baud=DEFAULT_BAUD, trace=None, on_tick=None):
    params = load_params(params_path)
    settings = config.DriveSettings()
    if structure is not None:
        try:
            settings.loop_structure = config.structure_by_name(structure)
        except ValueError as error:
            raise ConfigError(str(error)) from None
    brain = PythonBrain(Robot(DriveBrain(settings), build_id=build_id), baud=baud)
    twin = Twin(params, course_from_arg(course, seed), seed, brain, trace, on_tick)
    if hold is not None:
        if hold not in WHEELS:
            raise ConfigError("--hold must be left or right, got %r" % (hold,))
        twin.plant.hold_wheel(hold)
    return twin
