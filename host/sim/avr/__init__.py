"""The firmware's ELF as the twin's brain: simavr in lockstep with the plant
(firmware_brain), the Robot's layout read from the headers, the pins and the
motor bridges decoded."""
