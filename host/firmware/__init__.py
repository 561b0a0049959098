"""The host's side of the Uno firmware: building, sizing and flashing it
(`alex firmware build|size|flash`), and running it in simavr (uno_sim, cycles)."""
