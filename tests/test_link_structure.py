"""host/link/ keeps one concept per file and short functions, and one parser
reads an on/off switch for both the Session API and the console."""
import ast
import pathlib

import pytest

from host.link.errors import OutOfRange
from host.link.gains import gains_to_wire, parse_switch
from shared.protocol import messages as m

LINK = pathlib.Path(__file__).resolve().parent.parent / "host" / "link"
MAX_FUNCTION_LINES = 40


def test_no_function_in_host_link_is_over_40_lines():
    long = []
    for path in sorted(LINK.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append("%s:%s %d lines" % (path.name, node.name, lines))
    assert long == []


def test_request_has_no_private_flags_and_does_not_call_itself():
    tree = ast.parse((LINK / "session.py").read_text())
    request = next(node for node in ast.walk(tree)
                   if isinstance(node, ast.FunctionDef) and node.name == "request")
    assert not [a.arg for a in request.args.args if a.arg.startswith("_")]
    own = [node for node in ast.walk(request) if isinstance(node, ast.Call)
           and isinstance(node.func, ast.Attribute) and node.func.attr == "request"
           and isinstance(node.func.value, ast.Name) and node.func.value.id == "self"]
    assert own == []


@pytest.mark.parametrize("word", ["1", "on", "ON", "true", "True", "yes", " Yes "])
def test_switch_words_for_on(word):
    assert parse_switch(word) is True


@pytest.mark.parametrize("word", ["0", "off", "OFF", "false", "no"])
def test_switch_words_for_off(word):
    assert parse_switch(word) is False


@pytest.mark.parametrize("value, expected", [(True, True), (False, False), (1, True), (0, False)])
def test_switch_values(value, expected):
    assert parse_switch(value) is expected


@pytest.mark.parametrize("value", ["maybe", "", "2", 2, -1, None, 0.5])
def test_anything_else_is_no_switch(value):
    assert parse_switch(value) is None


def current_gains():
    from shared.drive.config import DEFAULT_GAINS
    return dict(zip(m.BY_NAME["SET_GAINS"].field_names, DEFAULT_GAINS.to_wire()))


@pytest.mark.parametrize("word", ["on", "yes", "true", "1"])
def test_gains_to_wire_reads_the_switch_with_the_same_parser(word):
    values = gains_to_wire(current_gains(), {"fuzzy": word})
    assert values[m.BY_NAME["SET_GAINS"].field_names.index("fuzzy")] == 1


def test_gains_to_wire_refuses_a_word_that_is_no_switch():
    with pytest.raises(OutOfRange, match="fuzzy is a switch"):
        gains_to_wire(current_gains(), {"fuzzy": "maybe"})


def test_motion_states_have_one_home():
    import host.console
    from shared.drive import brain
    assert brain.MOTION_STATES is m.MOTION_STATES
    assert [m.STATE_NAMES[s] for s in m.MOTION_STATES] == ["TURNING", "MOVING", "DRIVING"]
    assert not hasattr(host.console, "MOTION_STATES")  # the console asks messages
