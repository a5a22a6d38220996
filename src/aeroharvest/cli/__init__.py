"""The ``aeroharvest`` command line. User mistakes go to stderr with exit code 2, no traceback.

Every command that reports a result exits with the code of its status class
(:mod:`aeroharvest.status`): 0 answer found, 3 none in the range asked, 4 no answer established.

:data:`main` is the group (:mod:`~aeroharvest.cli.app`); each module beside it defines the commands of
one family of analyses, and this package registers them on the group: the command modules import
the group's shared options, never the other way round.
"""

from __future__ import annotations

from aeroharvest.cli import bifurcation, cases, cycles, linear, sweep, time
from aeroharvest.cli.app import METHODS, main

for _command in (
    cases.presets,
    cases.show,
    linear.flutter,
    linear.eigenvalues,
    linear.frf,
    time.simulate,
    time.search,
    cycles.lco,
    cycles.load,
    sweep.sweep_command,
    cases.plot,
    cases.reproduce,
    bifurcation.hopf,
    bifurcation.branch,
    bifurcation.boundary,
    time.march,
):
    main.add_command(_command)

__all__ = ["METHODS", "main"]
