"""Each firmware header that says it ports a module of shared/ names one that
exists (issue 19's mirror test, in the form today's flat
firmware_arduino/alex/src/ allows: a rename in shared/ that leaves a port
pointing at nothing fails here). A header's claim is the phrase "a port of
shared/X.py" (or "port, operation for operation, of shared/X.py") in its
opening comment."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "firmware_arduino" / "alex" / "src"
CLAIM = re.compile(r"\bport(?:, operation\s+for\s+operation,)?\s+of\s+`?(shared/[\w/]+\.py)",
                   re.IGNORECASE)


def opening_comment(text):
    lines = []
    for line in text.splitlines():
        if not line.startswith("//"):
            break
        lines.append(line[2:].strip())
    return " ".join(lines)


def claims(source=SOURCE):
    """{header: [shared module it says it ports]} for every header that says so."""
    found = {}
    for path in sorted(source.rglob("*.h")):
        named = CLAIM.findall(opening_comment(path.read_text()))
        if named:
            found[path.relative_to(source).as_posix()] = named
    return found


def broken(found, root=ROOT):
    return sorted((header, module) for header, modules in found.items()
                  for module in modules if not (root / module).is_file())


def test_every_port_names_a_module_of_shared_that_exists():
    found = claims()
    # the ports the firmware has: the drive brain's parts, the protocol, the
    # integer PID and fuzzy-PID, the identity and settings stores
    assert len(found) >= 10, found
    assert broken(found) == []


def test_a_port_of_a_module_that_is_gone_is_caught(tmp_path):
    header = tmp_path / "thing.h"
    header.write_text("// A thing: a port, operation for operation, of shared/gone/thing.py\n"
                      "#pragma once\n")
    assert broken(claims(tmp_path)) == [("thing.h", "shared/gone/thing.py")]
