"""python -m host: the `alex` CLI (host/cli/__init__.py), Ctrl-C at any point of its
start-up being exit 130 as in a command."""
try:
    from host.cli import main
except KeyboardInterrupt:       # before host/cli/__init__.py's own guard runs
    import sys
    print("alex: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())
