"""The integrator options, one validated object with one set of defaults, for every analysis.

``simulate``, ``limit_cycle``, the nonlinear flutter search, sweeps and the continuation all take
an :class:`IntegratorSettings`; an option that does not apply to the chosen method is an error
everywhere, never silently ignored.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from types import MappingProxyType
from typing import ClassVar, TypeVar

from aeroharvest.validation import (
    ParameterError,
    check_bool,
    check_choice,
    check_range,
    check_whole,
)

#: Fixed-step methods, then adaptive ones (compiled), then SciPy's reference.
FIXED_STEP = ("rk4",)
ADAPTIVE = ("rkf45", "tsit5", "dop853")
REFERENCE = ("scipy-dop853",)
METHODS = FIXED_STEP + ADAPTIVE + REFERENCE

DEFAULT_DT = 0.02
DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-12
DEFAULT_MAX_STEPS = 50_000_000

_Option = TypeVar("_Option")


def given(value: _Option | None, name: str) -> _Option:
    """An option that :class:`IntegratorSettings` filled in, read where it applies (RK4's ``dt``,
    an adaptive method's tolerances and ``max_steps``): validation sets every option that applies
    to the method, so ``None`` here is a caller's error, not a user's."""
    if value is None:
        raise ValueError(f"{name} is not set: it does not apply to the settings' method")
    return value


@dataclass(frozen=True, kw_only=True)
class IntegratorSettings:
    """How to integrate: the method and its options.

    Parameters
    ----------
    method : str, optional
        ``"rk4"`` (classical Runge-Kutta, fixed step ``dt``); compiled adaptive methods:
        ``"rkf45"`` (Runge-Kutta-Fehlberg 4(5), propagates its 4th-order solution), ``"tsit5"``
        (Tsitouras 5(4), with a 4th-order dense output) and ``"dop853"`` (Dormand-Prince
        8(5,3), with a 7th-order dense output); or ``"scipy-dop853"`` (SciPy's Dormand-Prince
        8(5,3): the independent reference).
    dt : float or None, optional
        RK4's step (default 0.02, in ``tau = omega_h t``); must divide the runs' lengths.
    rtol, atol : float, optional
        Adaptive methods: relative and absolute tolerances of the local error (default 1e-10,
        1e-12).
    first_step : float or None, optional
        Adaptive methods: the first step (default ``min(0.01, t_end)``).
    max_step : float or None, optional
        Adaptive methods: the largest step (default none).
    max_steps : int or None, optional
        Compiled adaptive methods: the most steps before a run stops with status ``max-steps``
        (default 5e7).
    fma : bool, optional
        Compiled methods: let the trajectory kernels fuse each multiply and add into one FMA
        instruction (default False). About 1.15 to 1.25x faster for DOP853 and 1.2x for the RK4 batch
        kernel on AVX2/AVX-512 machines, with results that differ in the last bits (about
        ``1e-13`` relative after 10,000 RK4 steps): the paper's pinned bits hold only without it,
        and a batch lane is no longer guaranteed to equal its single run bit for bit. It applies
        wherever these settings integrate (``simulate``, ``limit_cycle``'s runs, the search); the
        variational, continuation and peak-location kernels always evaluate in strict order.

    Raises
    ------
    ParameterError
        For an unknown method, an option out of range or one that does not apply to the method.

    Examples
    --------
    >>> import aeroharvest as ah
    >>> settings = ah.IntegratorSettings(method="dop853", rtol=1e-9)
    >>> settings.adaptive, settings.to_dict()["rtol"]
    (True, 1e-09)
    >>> settings.replace(method="rk4", dt=0.01).to_dict()
    {'method': 'rk4', 'dt': 0.01}
    """

    #: The kind of quantity (:data:`aeroharvest.model.scales.KINDS`) of each field with a unit:
    #: for an SI case, ``--setting`` gives it in SI (:func:`aeroharvest.units.settings_in_groups`).
    UNITS: ClassVar[Mapping[str, str]] = MappingProxyType(
        {"dt": "time", "first_step": "time", "max_step": "time"}
    )

    method: str = "rk4"
    dt: float | None = None
    rtol: float | None = None
    atol: float | None = None
    first_step: float | None = None
    max_step: float | None = None
    max_steps: int | None = None
    fma: bool = False

    def __post_init__(self) -> None:
        check_choice("method", self.method, METHODS)
        set_ = object.__setattr__
        check_bool("fma", self.fma)
        if self.fma and self.method in REFERENCE:
            raise ParameterError(
                f"fma = True does not apply to method = {self.method!r} (SciPy's, not compiled); "
                f"it applies to {', '.join(FIXED_STEP + ADAPTIVE)}"
            )

        def refuse(name: str, applies: str) -> None:
            value = getattr(self, name)
            if value is not None:
                raise ParameterError(
                    f"{name} = {value!r} does not apply to method = {self.method!r}; "
                    f"it applies to {applies}"
                )

        if self.method in FIXED_STEP:
            for name in ("rtol", "atol", "first_step", "max_step"):
                refuse(name, f"the adaptive methods ({', '.join(ADAPTIVE + REFERENCE)})")
            refuse("max_steps", f"the compiled adaptive methods ({', '.join(ADAPTIVE)})")
            dt = DEFAULT_DT if self.dt is None else check_range("dt", self.dt, above=0.0)
            set_(self, "dt", dt)
            return
        if self.dt is not None:
            raise ParameterError(
                f"dt = {self.dt!r} does not apply to method = {self.method!r}; it is RK4's step "
                "(an adaptive method's first step is first_step)"
            )
        set_(
            self,
            "rtol",
            DEFAULT_RTOL if self.rtol is None else check_range("rtol", self.rtol, above=0.0),
        )
        set_(
            self,
            "atol",
            DEFAULT_ATOL if self.atol is None else check_range("atol", self.atol, above=0.0),
        )
        if self.first_step is not None:
            set_(self, "first_step", check_range("first_step", self.first_step, above=0.0))
        if self.max_step is not None:
            set_(self, "max_step", check_range("max_step", self.max_step, above=0.0))
        if self.method in ADAPTIVE:
            value = DEFAULT_MAX_STEPS if self.max_steps is None else self.max_steps
            set_(self, "max_steps", check_whole("max_steps", value))
        else:
            refuse("max_steps", f"the compiled adaptive methods ({', '.join(ADAPTIVE)})")

    @property
    def adaptive(self) -> bool:
        """Whether the method chooses its own steps.

        Returns
        -------
        bool
            True for every method but ``rk4``.
        """
        return self.method not in FIXED_STEP

    def replace(self, **changes) -> IntegratorSettings:
        """A copy with ``changes``; options that no longer apply to a new method are dropped.

        Parameters
        ----------
        **changes
            New values of any options.

        Returns
        -------
        IntegratorSettings
            The new, validated settings.
        """
        values = {k: v for k, v in asdict(self).items() if v is not None}
        if "method" in changes and changes["method"] != self.method:
            values = {"method": changes["method"]}
            if self.fma and changes["method"] not in REFERENCE:
                values["fma"] = True  # it applies to every compiled method
        values.update(changes)
        return IntegratorSettings(**values)

    def to_dict(self) -> dict:
        """The options that apply (none of them None).

        Returns
        -------
        dict
            ``method`` and every option that applies to it and is set (``fma`` only when on).
        """
        return {k: v for k, v in asdict(self).items() if v is not None and v is not False}

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        """Every option's name.

        Returns
        -------
        tuple of str
            The names of the options, ``method`` first.
        """
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_options(
        cls, defaults: IntegratorSettings | None = None, **options
    ) -> IntegratorSettings:
        """Settings from keyword options (unknown names are an error) over ``defaults``.

        Parameters
        ----------
        defaults : IntegratorSettings, optional
            The settings the options change (default: ``IntegratorSettings()``).
        **options
            ``method`` and any options.

        Returns
        -------
        IntegratorSettings
            The validated settings.

        Raises
        ------
        ParameterError
            For an unknown option name or a value out of range.
        """
        unknown = sorted(set(options) - set(cls.option_names()))
        if unknown:
            raise ParameterError(
                f"unknown integrator option {unknown[0]!r}; allowed are "
                f"{', '.join(cls.option_names())}"
            )
        given = {k: v for k, v in options.items() if v is not None}
        if defaults is None:
            return cls(**given)
        return defaults.replace(**given) if given else defaults
