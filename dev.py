#!/usr/bin/env python3
"""Bootstrap for a fresh machine with only Python 3: `python3 dev.py demo|test|bench`.

Makes ./.venv, installs the project into it with the extras each job needs,
then runs the job. Standard library only, so it runs before anything is
installed.
"""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
PY = BIN / ("python.exe" if os.name == "nt" else "python")

JOBS = {
    # job: (extras, command run inside the venv)
    "demo": ("plot", [str(BIN / "alex"), "demo", "--json", "out/demo.json",
                      "--plot", "out/demo.png"]),
    "test": ("test,plot", [str(PY), "-m", "pytest", "-q"]),
    "bench": ("test", [str(PY), "tools/bench/run_all.py"]),
}


def run(cmd, **kw):
    print("+", " ".join(cmd), flush=True)
    return subprocess.run(cmd, cwd=str(ROOT), **kw).returncode


def ensure_venv():
    if PY.exists():
        return
    if run([sys.executable, "-m", "venv", str(VENV)]) == 0:
        return
    # Debian and Ubuntu split venv/ensurepip out of the python3 package.
    apt = ["apt-get", "install", "-y", "python3-venv"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        run(["apt-get", "update"])
        if run(apt) == 0 and run([sys.executable, "-m", "venv", "--clear", str(VENV)]) == 0:
            return
    sys.exit("dev.py: cannot create a virtual environment; install venv support "
             "first (Debian/Ubuntu: sudo " + " ".join(apt) + ") and run again")


def ensure_installed(extras):
    stamp = VENV / (".installed-" + extras.replace(",", "-"))
    pyproject = ROOT / "pyproject.toml"
    if stamp.exists() and stamp.stat().st_mtime >= pyproject.stat().st_mtime:
        return
    if run([str(PY), "-m", "pip", "install", "--quiet", "--upgrade", "pip"]) != 0 or \
            run([str(PY), "-m", "pip", "install", "--quiet", "-e", f".[{extras}]"]) != 0:
        sys.exit("dev.py: installing the project's dependencies failed (see above)")
    stamp.touch()


def main(argv):
    if len(argv) < 1 or argv[0] not in JOBS:
        sys.exit("usage: python3 dev.py {" + "|".join(JOBS) + "} [extra args for the job]")
    extras, cmd = JOBS[argv[0]]
    ensure_venv()
    ensure_installed(extras)
    env = dict(os.environ)
    env["PATH"] = str(BIN) + os.pathsep + env.get("PATH", "")
    env.pop("PYTHONPATH", None)
    return subprocess.run(cmd + argv[1:], cwd=str(ROOT), env=env).returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
