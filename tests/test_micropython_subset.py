"""Every file of shared/ and device/ compiles with mpy-cross and imports under
the real micropython binary: the handbook's MicroPython-subset rule, checked."""
import re

import pytest

from conftest import REPO_ROOT, run_micropython

CORE_FILES = sorted(
    p for d in ("shared", "device") for p in (REPO_ROOT / d).rglob("*.py"))
FORBIDDEN = re.compile(
    r"^\s*(from|import)\s+(typing|dataclasses|enum|abc|functools)\b", re.M)


def module_name(path):
    rel = path.relative_to(REPO_ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


@pytest.mark.parametrize("path", CORE_FILES, ids=lambda p: str(p.relative_to(REPO_ROOT)))
def test_compiles_with_mpy_cross(path, mpy_cross, tmp_path):
    import subprocess
    out = tmp_path / "out.mpy"
    result = subprocess.run([mpy_cross, "-o", str(out), str(path)],
                            capture_output=True, text=True, timeout=30)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("path", CORE_FILES, ids=lambda p: str(p.relative_to(REPO_ROOT)))
def test_no_cpython_only_imports(path):
    assert not FORBIDDEN.search(path.read_text()), f"{path} imports a CPython-only module"


def test_every_core_module_imports_under_micropython(micropython):
    names = [module_name(p) for p in CORE_FILES]
    script = "\n".join(f"import {n}" for n in names) + "\nprint('imported', %d)" % len(names)
    result = run_micropython(micropython, script)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"imported {len(names)}" in result.stdout


def test_shared_imports_nothing_of_the_project():
    bad = re.compile(r"^\s*(from|import)\s+(host|device)\b", re.M)
    for path in (REPO_ROOT / "shared").rglob("*.py"):
        assert not bad.search(path.read_text()), f"{path} imports from device/ or host/"
