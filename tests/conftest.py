"""Shared fixtures: the two shipped robots, loaded once per session."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import pytest  # noqa: E402

import jaxplan  # noqa: E402

ROBOTS = ("ur10", "fanuc_m20ia20m")


@pytest.fixture(scope="session")
def ur10():
    return jaxplan.load_robot("ur10")


@pytest.fixture(scope="session")
def fanuc():
    return jaxplan.load_robot("fanuc_m20ia20m")


@pytest.fixture(scope="session", params=ROBOTS)
def robot(request):
    return jaxplan.load_robot(request.param)
