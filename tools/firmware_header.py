"""The write / --check step of the tools that generate firmware headers from
shared/ (gen_firmware_fuzzy_uno.py, gen_firmware_protocol.py)."""


def write_or_check(header, text, argv, tool):
    """With --check in argv: 0 if header holds text, else 1 (it is stale).
    Otherwise writes text to header. tool: the generator, named in the message."""
    if "--check" in argv:
        if not header.exists() or header.read_text() != text:
            print("%s is stale: run python %s" % (header, tool))
            return 1
        print("%s is up to date" % header)
        return 0
    header.parent.mkdir(parents=True, exist_ok=True)
    header.write_text(text)
    print("wrote %s" % header)
    return 0
