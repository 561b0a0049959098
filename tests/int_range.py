"""A tracer that checks the handbook's +-2**30 rule while fixed-point code runs:
every int local of every line, every int return value, in the traced files."""
import sys

LIMIT = 1 << 30


def _check_frame_ints(frame, event, arg):
    for name, value in frame.f_locals.items():
        if isinstance(value, int) and not isinstance(value, bool):
            assert -LIMIT < value < LIMIT, (frame.f_code.co_name, name, value)
    if event == "return" and isinstance(arg, int) and not isinstance(arg, bool):
        assert -LIMIT < arg < LIMIT, (frame.f_code.co_name, "return", arg)


class IntsWithin2Pow30:
    """with IntsWithin2Pow30(("pid.py", "fixed.py")): ... traces those files."""

    def __init__(self, file_suffixes):
        self.file_suffixes = tuple(file_suffixes)

    def _tracer(self, frame, event, arg):
        if frame.f_code.co_filename.endswith(self.file_suffixes):
            _check_frame_ints(frame, event, arg)
            return self._local_tracer
        return None

    def _local_tracer(self, frame, event, arg):
        _check_frame_ints(frame, event, arg)
        return self._local_tracer

    def __enter__(self):
        self._old = sys.gettrace()
        sys.settrace(self._tracer)
        return self

    def __exit__(self, *exc):
        sys.settrace(self._old)
        return False


def assert_int_attributes_within(obj):
    for name, value in vars(obj).items():
        if isinstance(value, int) and not isinstance(value, bool):
            assert -LIMIT < value < LIMIT, (name, value)
