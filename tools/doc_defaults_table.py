#!/usr/bin/env python3
"""Rewrites docs/protocol.md's "GAINS field | default" table, and the settings
image of the defaults ("image:" line), from shared/drive/config.py when the
defaults change (tests/test_protocol_docs_defaults.py and
tests/test_settings_image.py check the doc against the code).

    python tools/doc_defaults_table.py          # rewrite the table in place
    python tools/doc_defaults_table.py --print  # just print it"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from shared.drive import config  # noqa: E402
from shared.drive import settings_image  # noqa: E402
from shared.protocol import messages as m  # noqa: E402

MEANING = {
    "kp_f_q16": "ALEX's forward Kp per control tick (docs/results.md; the seed's is 8)",
    "ki_f_q16": "forward Ki per tick (the seed's 0.001)",
    "kd_f_q16": "forward Kd per tick (the seed's 1)",
    "kp_a_q16": "steering Kp per tick (the seed's 20)",
    "ki_a_q16": "steering Ki per tick (the seed's 0)",
    "kd_a_q16": "steering Kd per tick (the seed's 1.35)",
    "fuzzy": "fuzzy self-tuning off",
    "ke_q16": "3 / 100: errors up to 100 ticks fill E's [-3, 3]",
    "kec_q16": "3 / 20: changes up to 20 ticks per tick fill EC's [-3, 3]",
    "kp_scale_q16": "kp_f x 0.5 / 3: Kp moves by up to +-50 %",
    "ki_scale_q16": "ki_f / 3: Ki from 0 to 2 x ki_f",
    "kd_scale_q16": "kd_f x 0.5 / 3",
}
HEADER = "| GAINS field | default | meaning |"
IMAGE_PREFIX = "image: "
DOC = Path(__file__).resolve().parent.parent / "docs" / "protocol.md"


def table():
    rows = [HEADER, "|---|---|---|"]
    for name, value in zip(m.BY_NAME["SET_GAINS"].field_names, config.DEFAULT_GAINS.to_wire()):
        real = "%g, " % (value / 65536.0) if name.endswith("_q16") else ""
        rows.append("| %s | %d | %s%s |" % (name, value, real, MEANING[name]))
    return rows


def image_line():
    image = settings_image.encode(config.DEFAULT_GAINS, config.DEFAULT_PARAMS)
    return IMAGE_PREFIX + image.hex(" ")


def main(argv):
    if "--print" in argv:
        print("\n".join(table() + ["", image_line()]))
        return 0
    lines = DOC.read_text().split("\n")
    start = lines.index(HEADER)
    end = start
    while end < len(lines) and lines[end].startswith("|"):
        end += 1
    lines[start:end] = table()
    at = [i for i, line in enumerate(lines) if line.startswith(IMAGE_PREFIX)]
    assert len(at) == 1, "docs/protocol.md must hold one line starting %r" % IMAGE_PREFIX
    lines[at[0]] = image_line()
    DOC.write_text("\n".join(lines))
    print("rewrote the gains table in", DOC.name)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
