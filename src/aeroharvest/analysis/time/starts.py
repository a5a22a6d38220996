"""Where a run starts: the case's initial conditions, or, if the case starts at the equilibrium
(no ``[initial]`` section), a small documented perturbation along the critical mode.

A section at rest at its equilibrium stays there whatever the speed: a time march from it
answers nothing. ``lco``, the paper's search and ``march`` then start on the critical eigenvector
of ``A(U)`` (the oscillatory mode with the largest real part), scaled so that its plunge ``h`` has
amplitude ``START_AMPLITUDE``, and say so in their message.
"""

from __future__ import annotations

import numpy as np

from aeroharvest.model import AeroelasticSystem, Case

#: Plunge amplitude of the perturbation a run from the equilibrium starts with (semichords).
START_AMPLITUDE = 1e-3


def critical_perturbation(
    case: Case, speed: float, amplitude: float = START_AMPLITUDE
) -> np.ndarray:
    """The critical mode at ``speed`` (real part of its eigenvector), ``h`` scaled to ``amplitude``."""
    from aeroharvest.analysis.linear.eigenvalues import eigenvalues_of_stack, oscillatory_growth

    system = AeroelasticSystem(case)
    matrix = system.state_matrix(speed)
    _, critical = oscillatory_growth(eigenvalues_of_stack(matrix[None]))
    values, vectors = np.linalg.eig(matrix)
    k = int(np.argmin(np.abs(values - critical[0])))
    h = system.index("h")
    vector = vectors[:, k] / vectors[h, k] if vectors[h, k] != 0 else vectors[:, k]
    return amplitude * np.real(vector)


def start_state(case: Case, speed: float) -> tuple[np.ndarray, str]:
    """The state a run of ``case`` at ``speed`` starts from, and how it was chosen."""
    state = AeroelasticSystem(case).initial_state()
    if np.any(state):
        return state, "from the case's initial conditions"
    return (
        critical_perturbation(case, speed),
        f"from the critical mode at h amplitude {START_AMPLITUDE:g} (the case starts at the "
        "equilibrium: no [initial] section)",
    )
