"""Colour recognition for the TCS3200: the seed's classifiers, the default one,
and the sensor model. Pure code: no I/O, no clock (see DESIGN.md).

    from shared.color import make_classifier
    result = make_classifier("default").classify_periods_us(252, 399, 258)
    result.color, result.confidence, result.memberships
"""
from shared.color.result import ColorResult, UNKNOWN
from shared.color.table41 import COLORS, VICTIMS, NEAR_CM, FAR_CM
from shared.color.classifiers import make_classifier, CLASSIFIER_NAMES
