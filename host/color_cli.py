"""Command group placeholder: filled in by its owner."""


def register(subparsers):
    pass
