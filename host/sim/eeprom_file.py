"""`alex twin --eeprom FILE`: the virtual Uno's EEPROM kept in a file, so what
SAVE stored survives from one twin run to the next, as on a real board.

The file holds the whole EEPROM, exactly EEPROM_BYTES bytes. A missing file is
an erased EEPROM (all 0xFF); it is written at the first SAVE. A file of
another size, a directory, or one that cannot be read or written is refused
before the twin starts, and left as it was. A file of the right size whose
image fails a check (a flipped byte) is not an error here: the robot boots on
its defaults and STATUS says so, which is what such a file is for.
Each EEPROM write of a SAVE (up to four: settings_image.save_writes) rewrites
the file with device.files.write_replacing, the safe write the calibration
uses: a fresh temporary file (mkstemp, so nothing planted at a guessable name
such as FILE.tmp<pid> is followed) renamed over it, so a run killed mid-SAVE
leaves the file as the EEPROM was between two of them, a state the two slots'
boot rule reads as the old settings or the new; a write that fails mid-run is
reported on stderr and the file keeps its old bytes. A FILE that is a symlink
stays one: its target is the file updated.
"""
import os
import sys

from shared.drive import settings_image
from shared.errors import AlexError

from device.files import real_target, write_replacing


class EepromFileError(AlexError):
    """An --eeprom file that cannot be the EEPROM."""


def _fail(path, why):
    raise EepromFileError("cannot use %s as the EEPROM: %s" % (path, why))


def load_eeprom(path):
    """The EEPROM held by path (a bytearray), or an erased one if it does not exist."""
    if os.path.isdir(path):
        _fail(path, "it is a directory; give a file name such as %s"
              % os.path.join(path, "eeprom.bin"))
    if not os.path.exists(path):
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            _fail(path, "no such directory: %s" % folder)
        if not os.access(folder, os.W_OK):
            _fail(path, "the directory %s is not writable" % folder)
        return settings_image.blank_eeprom()
    try:
        with open(path, "rb") as stream:
            data = stream.read(settings_image.EEPROM_BYTES + 1)
    except OSError as error:
        _fail(path, error.strerror or str(error))
    if len(data) != settings_image.EEPROM_BYTES:
        _fail(path, "it holds %s bytes; an EEPROM file holds exactly %d (the Uno's EEPROM). "
                    "Is it another file? It was left as it is"
              % ("more than %d" % settings_image.EEPROM_BYTES
                 if len(data) > settings_image.EEPROM_BYTES else "%d" % len(data),
                 settings_image.EEPROM_BYTES))
    if not os.access(path, os.W_OK):
        _fail(path, "it is not writable (SAVE could not keep anything)")
    return bytearray(data)


def file_writer(path, storage, log=None):
    """An on_storage_write hook for shared.drive.robot.Robot: the whole
    storage to path, atomically. A write that fails (a full disk) says so in
    one line on log (stderr) and leaves the file as it was; the twin goes on,
    as a board whose EEPROM write failed would."""
    def write(address, data):
        try:
            write_replacing(real_target(path), bytes(storage))
        except OSError as error:
            print("twin: SAVE could not write the EEPROM file %s (%s): it keeps what it held"
                  % (path, error.strerror or error), file=log or sys.stderr, flush=True)
    return write
