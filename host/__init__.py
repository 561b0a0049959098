"""ALEX's CPython side: serial link, console, twin and the `alex` CLI."""
