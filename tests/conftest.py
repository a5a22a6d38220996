import dataclasses

import pytest

from aeroharvest import presets


@pytest.fixture
def seed_qs():
    return presets.seed_quasi_steady()


@pytest.fixture
def seed_unsteady():
    return presets.seed_unsteady()


def without_harvester(case):
    initial = dataclasses.replace(case.initial, v=0.0)
    return dataclasses.replace(case, harvester=None, initial=initial)
