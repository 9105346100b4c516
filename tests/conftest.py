"""Shared pytest options (opt-in slow tests: ``--run-slow``) and the shared model fixtures."""
import pytest

import msketch_widgets as msk


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", default=False,
                     help="also run tests marked slow (e.g. rebuilding the prototype from source)")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow"):
        return
    skip_slow = pytest.mark.skip(reason="slow: run with --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip_slow)


@pytest.fixture(scope="module")
def shared_model():
    """One female Model per test module (tests get it back at rest through ``model``)."""
    return msk.Model("female")


@pytest.fixture
def model(shared_model):
    """The shared model back at its prototype state (undo is exact), default k, at rest."""
    while shared_model.undo():
        pass
    shared_model.k = 1.0
    if shared_model.current_pose != "A":
        shared_model.pose("A")
    return shared_model
