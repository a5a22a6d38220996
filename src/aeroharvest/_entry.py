"""The ``aeroharvest`` command (and ``python -m aeroharvest``): Ctrl-C while the command line
loads ends it at once, as the shell's 130, not with a traceback from inside an import."""

from __future__ import annotations

import signal


def main() -> None:
    """Load the command line with SIGINT's default action, then run it with Python's."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # while the modules load
    from aeroharvest.cli import main as commands

    signal.signal(signal.SIGINT, signal.default_int_handler)  # the commands take it from here
    commands()
