"""``/usr/bin/python3 -m compare``: see :mod:`compare.cli`. A Ctrl-C or SIGTERM while it starts (its imports
included) ends as one later does: one line, exit 130."""
import sys

from reference.commandline import guarded, interrupt_on_sigterm

interrupt_on_sigterm()


def start(argv):
    from compare.cli import main
    return main(argv)


sys.exit(guarded(start, None, ()))
