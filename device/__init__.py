"""ALEX's embedded runtime on the Raspberry Pi (or a MicroPython board).

Imports only shared/ and the MicroPython-compatible standard library at module
top; back-end packages (lgpio, RPi.GPIO) are imported lazily.
"""
