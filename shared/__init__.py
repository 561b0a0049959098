"""ALEX's pure core: no I/O, no clock, MicroPython-compatible.

Everything here runs unchanged on CPython and on MicroPython, and is the
reference that the C++ firmware is checked against (see tests/vectors/).
"""
