"""The architecture as one table of allowed imports: shared → device → host,
and inside host link → sim → apps → cli, the console beside the apps
(the README's layout). Every import of every module counts,
function-level ones too, so a lazy import cannot hide a back-arrow."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# A layer, by module prefix (the longest prefix wins), and the layers it may
# import besides its own. Everything else is a back-arrow or a tangle.
LAYERS = {
    "shared": (),
    "device": ("shared",),
    "host.link": ("shared",),
    "host.sim": ("shared", "device", "host.link", "host.util"),
    "host.firmware": ("shared", "host.sim", "host.util"),
    "host.console": ("shared", "device", "host.link", "host.util"),
    "host.apps": ("shared", "device", "host.link", "host.sim", "host.console", "host.firmware",
                  "host.util"),
    "host.cli": ("shared", "device", "host.link", "host.sim", "host.console", "host.apps",
                 "host.firmware", "host.util"),
    "host.util": ("shared", "device"),
    "host.main": ("host.cli",),
}
# host/'s top-level modules, by the layer they belong to.
TOP_LEVEL = {
    "host": "host.main", "host.__main__": "host.main",
    "host.output_path": "host.util", "host.file_lock": "host.util", "host.stdin_text": "host.util",
}


def layer_of(module):
    if module in TOP_LEVEL:
        return TOP_LEVEL[module]
    best = None
    for layer in LAYERS:
        if (module == layer or module.startswith(layer + ".")) and \
                (best is None or len(layer) > len(best)):
            best = layer
    return best


def modules():
    for top in ("shared", "device", "host"):
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join(parts), path


def imports(path, module):
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            for alias in node.names:
                # `from host.sim import plant` imports the module host.sim.plant;
                # `from host.sim.plant import Plant`, the module host.sim.plant
                sub = "%s.%s" % (name, alias.name)
                yield (sub if sub in KNOWN else name), node.lineno


KNOWN = set()


def back_arrows():
    KNOWN.update(module for module, _ in modules())
    found = []
    for module, path in modules():
        own = layer_of(module)
        assert own is not None, "%s is in no layer: add it to LAYERS or TOP_LEVEL" % module
        for name, line in imports(path, module):
            target = layer_of(name)
            if target is None or target == own or target in LAYERS[own]:
                continue
            found.append("%s:%d %s (%s) imports %s (%s)" % (
                path.relative_to(ROOT), line, module, own, name, target))
    return sorted(set(found))


def test_no_module_imports_against_the_layers():
    assert back_arrows() == []


def test_the_table_can_fail(tmp_path, monkeypatch):
    """A link module that imported the simulation would be caught."""
    monkeypatch.setitem(LAYERS, "host.link", ())
    assert any("host.link" in arrow and "(shared)" in arrow for arrow in back_arrows())


@pytest.mark.parametrize("module, layer", [
    ("host.sim.avr.firmware_brain", "host.sim"), ("host.apps.mission", "host.apps"),
    ("host.link.session", "host.link"), ("host.cli.twin", "host.cli"),
    ("shared.drive.robot", "shared"), ("device.tcs3200", "device"),
    ("host.console", "host.console")])
def test_modules_land_in_their_layer(module, layer):
    assert layer_of(module) == layer
