"""A ``decaying`` status quotes the rate of a decay: negative (issue 18: the pitch-cubic section
just below its Hopf speed decayed below the floor while the fit of its last, tiny peaks rose)."""

import re

import pytest

import aeroharvest as ah

PITCH_CUBIC = "lee-price-wong-pitch-cubic"


@pytest.mark.parametrize("fraction", [0.98, 0.995, 0.999])
def test_a_decaying_motion_reports_a_negative_rate_and_its_message_the_same(fraction):
    case = ah.load_case(PITCH_CUBIC)
    speed = fraction * ah.hopf(case).value
    cycle = ah.limit_cycle(case, speed=speed)
    assert cycle.status == "decaying", cycle.message
    assert cycle.measured_rate is not None and cycle.measured_rate < 0
    quoted = float(re.search(r"rate (-?[0-9.e+-]+)\)?$", cycle.message).group(1))
    assert quoted == pytest.approx(cycle.measured_rate, rel=1e-5)
