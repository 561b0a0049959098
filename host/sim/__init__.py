"""The simulated robot and the ports it offers: the plant, its courses and
parameters, the twin that steps it with a brain, the real-time pacing, the
simulated-time port, the in-process loop peer and its alexpeer:// and
alextwin:// URL handlers, the pty peer; avr/ runs the firmware in simavr.
Imports shared/ and host.link only."""
