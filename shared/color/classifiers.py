"""make_classifier(name): the one place that maps a name to a classifier."""
from shared.color.default_classifier import FeatureClassifier
from shared.color.seed import SeedClassifier, SeedRuleClassifier

CLASSIFIER_NAMES = ("default", "seed", "seed-rules")


def make_classifier(name="default", tables=None, references=None):
    if name == "default":
        return FeatureClassifier(tables, references)
    if name == "seed":
        return SeedClassifier()
    if name == "seed-rules":
        return SeedRuleClassifier()
    raise ValueError("no classifier %r: choose one of %s" % (name, ", ".join(CLASSIFIER_NAMES)))
