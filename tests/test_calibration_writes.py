"""Calibration writes that must not lose data: concurrent learns, planted
symlinks, device nodes, the .bak promise (issue 11, items 1 and 4)."""
import fcntl
import os
import subprocess
import sys

import pytest

from conftest import REPO_ROOT, run_alex
from device.calibration import Calibration, backup_calibration, load_calibration, save_calibration
from shared.errors import ConfigError


def sample_calibration():
    cal = Calibration((120.0, 130.5, 160.0, 400.0), (19600.0, 24400.0, 29400.0, 73000.0),
                      date="2026-12-12")
    cal.learn("red", (10867.5, 4273.5, 5883.5), 2.0)
    return cal


def calibrate(path):
    result = run_alex(["color", "calibrate", "--hal", "sim", "--output", str(path),
                       "--samples", "1"], stdin="\n\n")
    assert result.returncode == 0, result.stderr
    return result


def test_concurrent_learns_keep_every_colour(tmp_path):
    path = tmp_path / "c.toml"
    calibrate(path)
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    colours = ["red", "green", "blue", "orange", "purple", "white"]
    procs = [subprocess.Popen(
        [sys.executable, "-m", "host", "color", "learn", c, "--hal", "sim", "--calibration",
         str(path), "--distances", "2,8", "--samples", "1"], stdin=subprocess.PIPE,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=str(REPO_ROOT), env=env)
        for c in colours]
    for proc in procs:
        out, err = proc.communicate("\n\n", timeout=120)
        assert proc.returncode == 0, err
        assert "Learnt" in out
    learnt = load_calibration(str(path)).learnt
    assert sorted(learnt) == sorted(colours)
    assert all(len(learnt[c]) == 2 for c in colours)


def test_a_held_lock_times_out_with_a_named_error_and_writes_nothing(tmp_path, monkeypatch):
    from host import cli, file_lock
    path = tmp_path / "c.toml"
    calibrate(path)
    before = path.read_bytes()
    monkeypatch.setattr(file_lock, "LOCK_TIMEOUT_S", 0.3)
    monkeypatch.setattr(sys, "stdin", open(os.devnull))
    holder = open(str(path) + ".lock", "w")
    fcntl.flock(holder, fcntl.LOCK_EX)
    try:
        monkeypatch.setattr("host.cli.color._ask", lambda prompt, step: None)
        code = cli.main(["color", "learn", "red", "--hal", "sim", "--calibration", str(path),
                         "--distances", "2", "--samples", "1"])
    finally:
        holder.close()
    assert code == 2
    assert path.read_bytes() == before


def test_learn_after_a_recalibration_meanwhile_reexpresses_its_reading(tmp_path, monkeypatch):
    """The reading was taken under the references loaded first; the file was
    recalibrated before the merge: the sample is carried over, not mixed in raw."""
    import shutil
    from host import cli
    from host.cli import color as color_cli
    plain, racing = tmp_path / "plain.toml", tmp_path / "racing.toml"
    calibrate(plain)
    shutil.copy(str(plain), str(racing))
    original = load_calibration(str(plain))
    learn = ["color", "learn", "red", "--hal", "sim", "--distances", "2", "--samples", "1",
             "--calibration"]
    monkeypatch.setattr(color_cli, "_ask", lambda prompt, step: None)
    assert cli.main(learn + [str(plain)]) == 0

    def recalibrate_meanwhile(prompt, step):
        doubled = Calibration(original.dark_hz, tuple(2 * w for w in original.white_hz),
                              date=original.date)
        save_calibration(doubled, str(racing))
    monkeypatch.setattr(color_cli, "_ask", recalibrate_meanwhile)
    assert cli.main(learn + [str(racing)]) == 0
    plain_cal, racing_cal = load_calibration(str(plain)), load_calibration(str(racing))
    assert racing_cal.white_hz[0] == 2 * original.white_hz[0]
    expected = plain_cal.normalised(plain_cal.learnt["red"][0][:3])
    got = racing_cal.normalised(racing_cal.learnt["red"][0][:3])
    assert got == pytest.approx(expected, rel=1e-3)


def test_a_planted_tmp_symlink_is_not_followed(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    os.symlink(str(victim), str(tmp_path / "cal.toml.tmp"))
    calibrate(tmp_path / "cal.toml")
    assert victim.read_text() == "precious\n"
    assert not os.path.islink(str(tmp_path / "cal.toml"))
    load_calibration(str(tmp_path / "cal.toml"))


def test_a_symlinked_calibration_updates_its_target_and_stays_a_link(tmp_path):
    real = tmp_path / "real.toml"
    save_calibration(sample_calibration(), str(real))
    link = tmp_path / "cal.toml"
    os.symlink("real.toml", str(link))
    calibrate(link)
    assert os.path.islink(str(link))
    assert load_calibration(str(real)).learnt["red"]   # the learnt colour carried over into it
    assert (tmp_path / "cal.toml.bak").is_file()


def test_a_device_node_output_is_refused_before_any_prompt(tmp_path):
    result = run_alex(["color", "calibrate", "--hal", "sim", "--output", "/dev/null"], stdin="")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "not a regular file" in result.stderr and "Dark" not in result.stdout
    assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")
    with pytest.raises(ConfigError) as info:
        save_calibration(sample_calibration(), "/dev/null")
    assert "not a regular file" in str(info.value)


def test_an_output_under_a_file_is_refused_before_any_prompt(tmp_path):
    (tmp_path / "afile").write_text("x")
    result = run_alex(["color", "calibrate", "--hal", "sim", "--output",
                       str(tmp_path / "afile" / "sub" / "c.toml")], stdin="")
    assert result.returncode == 2 and "is a file, not a directory" in result.stderr
    assert "Dark" not in result.stdout


def test_bad_samples_are_refused_before_any_prompt(tmp_path):
    for command in (["calibrate", "--output", str(tmp_path / "c.toml")],
                    ["learn", "red", "--calibration", str(tmp_path / "c.toml")]):
        result = run_alex(["color", *command, "--hal", "sim", "--samples", "0"], stdin="")
        assert result.returncode == 2 and "Traceback" not in result.stderr
        assert "Dark" not in result.stdout and "Hold" not in result.stdout


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads any file")
def test_an_unreadable_old_file_is_not_overwritten_without_its_backup(tmp_path):
    path = tmp_path / "cal.toml"
    save_calibration(sample_calibration(), str(path))
    path.chmod(0)
    try:
        result = run_alex(["color", "calibrate", "--hal", "sim", "--output", str(path),
                           "--samples", "1"], stdin="\n\n")
        assert result.returncode == 2 and "cannot keep a copy" in result.stderr
    finally:
        path.chmod(0o644)
    assert load_calibration(str(path)).learnt["red"]


def test_an_unreadable_old_file_is_an_error_for_backup(tmp_path, monkeypatch):
    """The same promise, as root can test it: reading the old file fails."""
    from device import calibration
    path = tmp_path / "cal.toml"
    save_calibration(sample_calibration(), str(path))

    def unreadable(*args, **kwargs):
        raise PermissionError(13, "Permission denied")
    monkeypatch.setattr(calibration, "read_small_file", unreadable)
    with pytest.raises(ConfigError) as info:
        backup_calibration(str(path))
    assert "cannot keep a copy" in str(info.value) and "nothing was written" in str(info.value)
    assert not (tmp_path / "cal.toml.bak").exists()


def test_a_full_disk_leaves_no_empty_backup_and_keeps_the_old_one(tmp_path, monkeypatch):
    from device import calibration
    path = tmp_path / "cal.toml"
    save_calibration(sample_calibration(), str(path))
    (tmp_path / "cal.toml.bak").write_text("the older backup\n")
    real_fdopen = os.fdopen

    class FullDisk:
        def __init__(self, handle):
            self.handle = handle

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()

        def write(self, data):
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fdopen", lambda fd, mode: FullDisk(real_fdopen(fd, mode)))
    with pytest.raises(ConfigError) as info:
        calibration.backup_calibration(str(path))
    assert "No space left" in str(info.value)
    assert (tmp_path / "cal.toml.bak").read_text() == "the older backup\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal.toml", "cal.toml.bak"]


def test_a_planted_bak_symlink_is_replaced_not_followed(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    path = tmp_path / "cal.toml"
    save_calibration(sample_calibration(), str(path))
    os.symlink(str(victim), str(tmp_path / "cal.toml.bak"))
    backup_calibration(str(path))
    assert victim.read_text() == "precious\n"
    assert not os.path.islink(str(tmp_path / "cal.toml.bak"))


def test_learns_disk_error_names_an_option_learn_has(tmp_path, monkeypatch):
    from host import cli
    from host.cli import color as color_cli
    path = tmp_path / "c.toml"
    calibrate(path)
    monkeypatch.setattr(color_cli, "_ask", lambda prompt, step: None)

    def refuse(src, dst):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "replace", refuse)
    errors = []
    monkeypatch.setattr(sys, "stderr", type("E", (), {"write": lambda s, t: errors.append(t),
                                                       "flush": lambda s: None})())
    assert cli.main(["color", "learn", "red", "--hal", "sim", "--calibration", str(path),
                     "--distances", "2", "--samples", "1"]) == 2
    text = "".join(errors)
    assert "No space left" in text and "--calibration" in text and "--output" not in text
