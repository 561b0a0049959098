"""What every classifier returns."""
from collections import namedtuple

UNKNOWN = "unknown"

# color: a name or UNKNOWN; confidence in [0, 1]; memberships: {colour: degree}
ColorResult = namedtuple("ColorResult", ("color", "confidence", "memberships"))


def result_to_dict(result, digits=3):
    memberships = {}
    for name in result.memberships:
        memberships[name] = round(result.memberships[name], digits)
    return {"color": result.color, "confidence": round(result.confidence, digits),
            "memberships": memberships}
