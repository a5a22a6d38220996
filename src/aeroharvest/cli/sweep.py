"""The ``sweep`` command: any quantity over the Cartesian product of case keys and speeds."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from aeroharvest.cli.app import (
    case_options,
    resolve_case,
)
from aeroharvest.cli.costs import budget_option, check_work
from aeroharvest.cli.estimates import sweep_work
from aeroharvest.cli.settings import SWEEP_SETTINGS, parse_settings
from aeroharvest.cli.support import (
    SettingOption,
    netcdf_out,
    user_errors,
)
from aeroharvest.cli.units import range_in_groups, si_sweep_keys, si_sweep_values, sweep_dataset
from aeroharvest.validation import ParameterError


@click.command(name="sweep")
@case_options
@click.option(
    "--vary",
    "varies",
    multiple=True,
    required=True,
    metavar="KEY=START:STOP:N",
    help="A varied key and its values (START:STOP:N inclusive, or a,b,c); repeatable. "
    "KEY is section.key or speed.",
)
@click.option(
    "--log",
    "log_keys",
    multiple=True,
    metavar="KEY",
    help="Space this key's START:STOP:N logarithmically.",
)
@click.option(
    "--quantity",
    type=click.Choice(list(SWEEP_SETTINGS)),
    default="flutter",
    show_default=True,
)
@click.option(
    "--setting",
    "setting_pairs",
    cls=SettingOption,
    multiple=True,
    metavar="KEY=VALUE",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="NetCDF file (.nc is added to a FILE without a suffix); an interrupted sweep rerun with "
    "the same arguments resumes. Locked (FILE.lock) while the sweep runs.",
)
@click.option(
    "--force",
    is_flag=True,
    help="Overwrite --out if it is not this sweep's result; discard another sweep's unfinished "
    "store at FILE.partial.",
)
@click.option("--workers", type=int, default=None, help="Local processes (default: all cores).")
@click.option("--batch-size", type=int, default=None, help="Points per task.")
@click.option(
    "--scheduler",
    default=None,
    metavar="tcp://HOST:PORT",
    help="Run on a Dask distributed scheduler (needs aeroharvest[dask]).",
)
@budget_option
@user_errors
def sweep_command(
    case,
    assignments,
    no_harvester,
    varies,
    log_keys,
    quantity,
    setting_pairs,
    out,
    force,
    workers,
    batch_size,
    scheduler,
) -> None:
    """Sweep a quantity over the Cartesian product of varied keys; results saved to --out.

    Ctrl-C (or SIGTERM) stops it within a second or so, keeping every finished batch: run the
    same command again to resume.
    """
    from aeroharvest.sweeps import check_sweep_size, parse_range, range_count, sweep

    resolved = resolve_case(case, assignments, no_harvester)
    out = netcdf_out(out)
    texts = {}
    for item in varies:
        if "=" not in item:
            raise ParameterError(
                f"--vary {item!r}: write KEY=START:STOP:N, e.g. harvester.kappa=2e-6:10e-6:9"
            )
        key, text = item.split("=", 1)
        if key.strip() in texts:
            raise ParameterError(
                f"--vary {key.strip()!r} is given twice: give all its values in one --vary"
            )
        if no_harvester and key.strip().startswith("harvester."):
            raise ParameterError(
                f"--vary {key.strip()!r} and --no-harvester contradict each other: without the "
                "harvester there is no such key"
            )
        if any(a.split("=", 1)[0].strip() == key.strip() for a in assignments):
            raise ParameterError(
                f"--vary {key.strip()!r} and --set {key.strip()}=... contradict each other: the "
                "key is either varied or set"
            )
        texts[key.strip()] = text.strip()
    for key in log_keys:
        if key not in texts:
            raise ParameterError(f"--log {key!r} names no --vary key")
    if quantity is not None and all(range_count(t) > 0 for t in texts.values()):
        # before the values exist: 10^9 points are refused here, not by the memory they take
        check_sweep_size(tuple(range_count(t) for t in texts.values()), quantity, resolved)
    sips = si_sweep_keys(resolved, texts)  # an SI case: SI keys, in their units
    vary = {
        (sips[key].key if key in sips else key): si_sweep_values(
            sips, key, parse_range(text, log=key in log_keys, option=f"--vary {key}=")
        )
        for key, text in texts.items()
    }
    settings = parse_settings(setting_pairs)
    if resolved.scales is not None and settings:  # an SI case's settings: s, m/s and m
        import importlib

        from aeroharvest.units import settings_in_groups

        module, name = SWEEP_SETTINGS[quantity].rsplit(".", 1)
        kind = getattr(importlib.import_module(module), name)
        settings = settings_in_groups(kind, settings, resolved.scales)
    estimated = {  # the estimate's speeds in the groups
        key: range_in_groups(text, sips[key].factor) if key in sips else text
        for key, text in texts.items()
    }
    check_work(sweep_work(resolved, quantity, settings, estimated, workers))
    client = None
    if scheduler is not None:
        from aeroharvest.storage import check_output
        from aeroharvest.sweeps import make_plan
        from aeroharvest.sweeps.executors import dask_client

        plan = make_plan(resolved, vary, quantity, settings)  # mistakes first, then connect
        if out.suffix != ".nc":
            raise ParameterError(f"--out {str(out)!r}: the file must end in .nc")
        check_output(out, kind="sweep", force=force, identity=plan.fingerprint())
        client = dask_client(scheduler)
    try:
        data = sweep(
            resolved,
            vary,
            quantity,
            settings=settings,
            store=out,
            workers=workers,
            batch_size=batch_size,
            client=client,
            force=force,
            finish=(lambda done: sweep_dataset(done, sips, resolved)) if sips else None,
        )
    finally:
        if client is not None:
            client.close()
    click.echo(f"wrote {out}: {status_summary(data)}")
    best = best_class(data)
    if best != 0:  # a map with no answer anywhere is not a result: its best point's class
        click.echo(
            "error: no point of the sweep has an answer: see the statuses above, and each "
            "point's message in the file",
            err=True,
        )
        sys.exit(best)


def best_class(data) -> int:
    """The best exit class among a sweep's points: 0 when at least one has an answer.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> best_class(xr.Dataset({"status": ("speed", np.array(["decaying", "error"]))}))
    3
    """
    from aeroharvest.status import exit_code

    return min(exit_code(str(s)) for s in data["status"].values.ravel())


def status_summary(data) -> str:
    """A sweep's points counted by status, those without an answer named as such.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> statuses = np.array(["limit-cycle", "not-settled", "not-settled", "error"])
    >>> print(status_summary(xr.Dataset({"status": ("speed", statuses)})))  # doctest: +ELLIPSIS
    4 points (4 speed): 2 not-settled, 1 error, 1 limit-cycle; 3 without an answer (see ...)
    """
    from collections import Counter

    from aeroharvest.status import exit_code

    counts = Counter(str(s) for s in data["status"].values.ravel())
    shape = " x ".join(f"{n} {k}" for k, n in data.sizes.items())
    tally = ", ".join(f"{n} {s}" for s, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))
    unanswered = sum(n for s, n in counts.items() if exit_code(s) != 0)
    text = f"{data['status'].size} points ({shape}): {tally}"
    if unanswered:
        text += f"; {unanswered} without an answer (see each point's status and message)"
    return text
