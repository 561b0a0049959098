"""`alex console --record FILE.csv`: telemetry samples as CSV, flushed at
least every RECORD_FLUSH_S; a write that fails is one line, the console goes on."""

import csv
import threading
import time

from shared.errors import AlexError
from shared.protocol import messages as m

from host.output_path import check_output_path, make_parents


RECORD_FLUSH_S = 0.25  # the CSV reaches the disk at least this often


class Recorder:
    """Telemetry to CSV, one row per sample, header first.

    Made before the link is up, so a bad path is refused before anything
    happens, but the file is opened only by open(), once the link is up: a
    console that cannot connect leaves an existing file as it was. The path
    is checked by the CLI's one rule (host/output_path.py: not the --script
    file, not a directory, a writable place; missing folders are made at
    open). An existing file is never cut down silently: it is refused unless
    mode is "a" (append rows; a header only if the file is empty) or "w" (--force).
    A write error (a full disk) stops the recording, is reported once, and
    makes the console's exit code non-zero."""

    def __init__(self, path, mode=None, script_path=None, on_error=None):
        self.path = path
        self.mode = mode
        self.on_error = on_error
        self.error = None
        self.file = None
        self.lock = threading.Lock()
        self.rows = 0
        self.columns = ["host_time_s", "seq"] + list(m.BY_NAME["TELEMETRY"].field_names)
        self._check(script_path)

    def _fail(self, why):
        raise AlexError("cannot write the record file %s: %s" % (self.path, why))

    def _check(self, script_path):
        check_output_path(self.path, "--record", inputs=[("--script", script_path)],
                          force=self.mode is not None, label="the record file",
                          example="run.csv", force_hint=(
                              "it exists and would be overwritten: pass --append to add rows "
                              "to it, --force to replace it, or choose another name"))

    def open(self):
        mode = self.mode or "w"
        make_parents(self.path, "--record", label="the record file")
        try:
            self.file = open(self.path, mode, newline="")
        except OSError as error:
            self._fail("%s (check the directory exists and is writable)"
                       % (error.strerror or error))
        try:
            if mode == "w" or self.file.tell() == 0:
                csv.writer(self.file).writerow(self.columns)
            self.file.flush()  # the header is on disk before the first sample
        except OSError as error:
            try:
                self.file.close()
            except OSError:
                pass
            self._fail(error.strerror or str(error))
        self.writer = csv.writer(self.file)
        self._flushed = time.monotonic()

    def _write_failed(self, error):
        """Called with the lock held."""
        self.error = "recording stopped: cannot write %s (%s); %d row(s) recorded" % (
            self.path, error.strerror or error, self.rows)
        try:
            self.file.close()
        except OSError:
            pass
        if self.on_error:
            self.on_error(self.error)

    def __call__(self, sample):
        with self.lock:
            if self.file is None or self.file.closed:
                return
            try:
                self.writer.writerow(["%.6f" % sample["host_time_s"]] +
                                     [sample[c] for c in self.columns[1:]])
                self.rows += 1
                now = time.monotonic()
                if now - self._flushed >= RECORD_FLUSH_S:
                    self.file.flush()
                    self._flushed = now
            except OSError as error:
                self._write_failed(error)

    def close(self):
        with self.lock:
            if self.file is not None and not self.file.closed:
                try:
                    self.file.close()
                except OSError as error:
                    self._write_failed(error)
