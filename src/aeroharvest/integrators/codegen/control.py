"""The step-size control of the adaptive kernels in generated source, written once: the error norm of
a step and the rule that turns it into the next step's size (Hairer's PI controller, or the
elementary rule of a method without a :class:`~aeroharvest.integrators.tableaus.StepControl`).

The single-trajectory kernel (:func:`~aeroharvest.integrators.codegen.trajectory.adaptive_source`)
branches on the outcome; the batch kernel
(:func:`~aeroharvest.integrators.codegen.batch.adaptive_batch_source`) computes both outcomes and
selects one. Both take their lines from :class:`PIController`, so that the formula and its
constants are written here only and a batch lane takes the single run's steps, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

from aeroharvest.integrators.tableaus import StepControl, Tableau

#: ``norm^alpha``: the error's part of both factors (computed once by the batch kernel).
POWER = "norm**alpha"

#: ``err_old`` before the first accepted step, and its floor after one.
ERROR_FLOOR = "1e-4"


def error_norm_lines(tableau: Tableau, n: int, indent: str) -> list[str]:
    """``norm``: the scaled error of the step ``y -> z`` (``e``, and ``d`` where there is a
    secondary estimate), with ``scale_i = atol + rtol max(|y_i|, |z_i|)``.

    The RMS of ``e_i / scale_i``; with a secondary estimate, Hairer's DOP853 combination
    ``|e|^2 / sqrt(n (|e|^2 + 0.01 |d|^2))`` (zero when both are). Not finite: ``1e10``.
    """
    lines = [f"{indent}norm = 0.0"]
    secondary = tableau.secondary_error_weights is not None
    if secondary:
        lines.append(f"{indent}norm3 = 0.0")
    for j in range(n):
        lines += [
            f"{indent}scale = atol + rtol * max(abs(y{j}), abs(z{j}))",
            f"{indent}norm += (e{j} / scale) ** 2",
        ]
        if secondary:
            lines.append(f"{indent}norm3 += (d{j} / scale) ** 2")
    if secondary:
        lines += [
            f"{indent}denominator = norm + 0.01 * norm3",
            f"{indent}if denominator > 0.0:",
            f"{indent}    norm = norm / np.sqrt({float(n)!r} * denominator)",
        ]
    else:
        lines.append(f"{indent}norm = np.sqrt(norm / {n})")
    lines += [f"{indent}if not np.isfinite(norm):", f"{indent}    norm = 1e10"]
    return lines


def cut_factor_lines(indent: str, factor: str = "factor") -> list[str]:
    """After an accepted step that was cut at a switching surface: the step proposed before the
    cut (``proposal``), not one grown from the short step ``h``."""
    return [f"{indent}if cut:", f"{indent}    {factor} = proposal / h"]


@dataclass(frozen=True)
class PIController:
    """Hairer's PI step-size control (:class:`~aeroharvest.integrators.tableaus.StepControl`) in
    generated source.

    After a step of error ``norm`` the next step is ``h * factor``: accepted,
    ``factor = 1 / clip(norm^alpha / err_old^beta / safety, 1 / max_factor, 1 / min_factor)``, at
    most 1 right after a rejection, and ``err_old = max(norm, 1e-4)``; rejected,
    ``factor = 1 / min(1 / min_factor, norm^alpha / safety)``.
    """

    control: StepControl

    def constant_lines(self, indent: str = "    ") -> list[str]:
        """The controller's constants, as the factors' lines name them."""
        c = self.control
        return [
            f"{indent}alpha = {float(c.alpha)!r}",
            f"{indent}beta = {float(c.beta)!r}",
            f"{indent}safety = {float(c.safety)!r}",
            f"{indent}smallest = {1.0 / float(c.max_factor)!r}",
            f"{indent}largest = {1.0 / float(c.min_factor)!r}",
        ]

    def setup_lines(self, indent: str = "    ") -> list[str]:
        """The constants and the state of one trajectory's controller."""
        return [
            *self.constant_lines(indent),
            f"{indent}err_old = {ERROR_FLOOR}",
            f"{indent}rejected_last = False",
        ]

    @staticmethod
    def accepted_factor_lines(indent: str, factor: str, power: str = POWER) -> list[str]:
        """``factor`` after an accepted step (``power``: an expression of ``norm^alpha``)."""
        return [
            f"{indent}quotient = {power} / err_old**beta / safety",
            f"{indent}{factor} = 1.0 / max(smallest, min(largest, quotient))",
            f"{indent}if rejected_last:",
            f"{indent}    {factor} = min({factor}, 1.0)",
        ]

    @staticmethod
    def rejected_factor(power: str = POWER) -> str:
        """The factor after a rejected step, an expression."""
        return f"1.0 / min(largest, {power} / safety)"

    #: ``err_old`` after an accepted step, an expression.
    memory = f"max(norm, {ERROR_FLOOR})"

    def accepted_lines(self, indent: str) -> list[str]:
        """One trajectory's ``factor`` after an accepted step; moves ``err_old`` on."""
        return [
            *self.accepted_factor_lines(indent, "factor"),
            f"{indent}err_old = {self.memory}",
            f"{indent}rejected_last = False",
        ]

    def rejected_lines(self, indent: str) -> list[str]:
        """One trajectory's ``factor`` after a rejected step."""
        return [f"{indent}factor = {self.rejected_factor()}", f"{indent}rejected_last = True"]


@dataclass(frozen=True)
class ElementaryController:
    """The step-size rule of a method without a
    :class:`~aeroharvest.integrators.tableaus.StepControl` (RKF45): the step scales by
    ``0.9 norm^(-1/error_order)`` within ``[0.2, 5]`` (by 5 after an exact step)."""

    error_order: int

    def setup_lines(self, indent: str = "    ") -> list[str]:
        return [f"{indent}exponent = -1.0 / {float(self.error_order)!r}"]

    def accepted_lines(self, indent: str) -> list[str]:
        growth = "min(5.0, max(0.2, 0.9 * norm**exponent))"
        return [f"{indent}factor = 5.0 if norm == 0.0 else {growth}"]

    def rejected_lines(self, indent: str) -> list[str]:
        return [f"{indent}factor = max(0.2, 0.9 * norm**exponent)"]


def controller_of(tableau: Tableau) -> PIController | ElementaryController:
    """The step-size control of the embedded pair ``tableau``."""
    if tableau.control is not None:
        return PIController(tableau.control)
    if tableau.error_order is None:
        raise ValueError(f"{tableau.name} has no error estimate: it cannot control its step")
    return ElementaryController(tableau.error_order)


def pi_controller_of(tableau: Tableau) -> PIController:
    """The PI controller of ``tableau``, which must have a
    :class:`~aeroharvest.integrators.tableaus.StepControl`."""
    if tableau.control is None:
        raise ValueError(f"{tableau.name} has no StepControl: the adaptive batch needs one")
    return PIController(tableau.control)
