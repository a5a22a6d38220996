"""Status codes of the compiled integrators, shared by every generated kernel.

The kernels themselves are generated from the vector field and the tableau
(:mod:`aeroharvest.integrators.codegen`); a run that leaves the finite range or a bound stops with
one of these codes and keeps what it computed.
"""

from __future__ import annotations

SUCCESS = 0
NON_FINITE = 1
OUT_OF_BOUNDS = 2
MAX_STEPS = 3
STEP_TOO_SMALL = 4
STOPPED = 5

#: The trajectory kernels read the stop flag (:mod:`~aeroharvest.integrators.stop_flag`) once every
#: this many steps: a memory load, far below 1% of a step's cost.
POLL_STEPS = 256

STATUS_MESSAGES = {
    SUCCESS: "completed",
    NON_FINITE: "the state became non-finite (the motion blew up); the run stopped there",
    OUT_OF_BOUNDS: "a state passed its bound (the motion grows without limit); the run stopped there",
    MAX_STEPS: "the step limit was reached before t_end; raise max_steps or loosen the tolerance",
    STEP_TOO_SMALL: "the adaptive step fell below its minimum; the problem may be stiff or blowing up",
    STOPPED: "stopped by a signal (SIGINT or SIGTERM); the run is kept up to there",
}
