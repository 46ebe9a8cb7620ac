"""The one bad-input error of the comparison harness: what its commands refuse (exit status 2, one line)."""


class BadInput(ValueError):
    """Input that a command of ``python3 -m compare`` refuses: runs that cannot be compared (different discs,
    packings, sampling), an option that does not fit, an output it will not write; exit status 2."""
