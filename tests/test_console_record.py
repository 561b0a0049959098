"""`alex console --record`: never clobber a file (issue 11, item 2), and a
write error is one line and a non-zero exit (item 12)."""
import csv

from conftest import run_alex
from host.console import Recorder
from shared.protocol import messages as m


def script(tmp_path, text, name="run.txt"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_a_console_that_cannot_connect_leaves_the_record_file_alone(tmp_path):
    record = tmp_path / "run.csv"
    record.write_text("data\n")
    for extra in ([], ["--force"], ["--append"]):
        result = run_alex(["console", str(tmp_path / "nope"), "--record", str(record), *extra],
                          stdin="ping\n")
        assert result.returncode == 2 and "Traceback" not in result.stderr
        assert record.read_text() == "data\n", extra


def test_the_record_may_not_be_the_script(tmp_path):
    path = script(tmp_path, "ping\n")
    for record in (path, str(tmp_path) + "/./run.txt"):
        result = run_alex(["console", "alexpeer://", "--script", path, "--record", record,
                           "--force"])
        assert result.returncode == 2 and "--script file" in result.stderr
        assert open(path).read() == "ping\n"


def test_an_existing_record_is_refused_without_append_or_force(tmp_path):
    record = tmp_path / "run.csv"
    record.write_text("data\n")
    path = script(tmp_path, "ping\n")
    result = run_alex(["console", "alexpeer://", "--script", path, "--record", str(record)])
    assert result.returncode == 2 and "--append" in result.stderr and "--force" in result.stderr
    assert record.read_text() == "data\n"
    both = run_alex(["console", "alexpeer://", "--script", path, "--record", str(record),
                     "--append", "--force"])
    assert both.returncode == 2 and record.read_text() == "data\n"


def test_append_adds_rows_and_force_replaces(tmp_path):
    record = tmp_path / "run.csv"
    path = script(tmp_path, "telemetry on 50\nsleep 0.3\ntelemetry off\n")
    first = run_alex(["console", "alexpeer://", "--script", path, "--record", str(record)])
    assert first.returncode == 0, first.stderr
    rows_first = list(csv.reader(record.open()))
    again = run_alex(["console", "alexpeer://", "--script", path, "--record", str(record),
                      "--append"])
    assert again.returncode == 0, again.stderr
    rows = list(csv.reader(record.open()))
    assert rows[:len(rows_first)] == rows_first and len(rows) > len(rows_first)
    assert sum(1 for r in rows if r[0] == "host_time_s") == 1       # one header
    forced = run_alex(["console", "alexpeer://", "--script", path, "--record", str(record),
                       "--force"])
    assert forced.returncode == 0, forced.stderr
    assert len(list(csv.reader(record.open()))) < len(rows)


def test_record_to_a_full_device_is_one_line(tmp_path):
    path = script(tmp_path, "ping\n")
    result = run_alex(["console", "alexpeer://", "--script", path, "--record", "/dev/full"])
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines() == [
        "alex: error: cannot write the record file /dev/full: No space left on device"]


def test_a_write_error_mid_run_stops_the_recording_and_is_reported_once(tmp_path):
    notes = []
    recorder = Recorder(str(tmp_path / "r.csv"), on_error=notes.append)
    recorder.open()
    sample = {"host_time_s": 1.0, "seq": 0}
    sample.update({name: 0 for name in m.BY_NAME["TELEMETRY"].field_names})
    recorder(sample)

    class Full:
        closed = False

        def writerow(self, row):
            raise OSError(28, "No space left on device")

        def close(self):
            self.closed = True
    recorder.writer = recorder.file = Full()
    recorder(sample)
    recorder(sample)
    recorder.close()
    assert len(notes) == 1 and "No space left" in notes[0] and "1 row(s)" in notes[0]
    assert recorder.error
