"""Shared fixtures: the default parameter set and its models."""

import os

import numpy as np
import pytest

from uvms_fmu.physics.params import load_parameters
from uvms_fmu.app.reference import UVMSModel


@pytest.fixture(scope="session")
def params():
    return load_parameters()


@pytest.fixture(scope="session")
def model(params):
    return UVMSModel.from_parameters(params)


@pytest.fixture
def rng():
    return np.random.default_rng(20190701)


@pytest.fixture(scope="session")
def uvms_fmus(tmp_path_factory):
    """The package's FMUs and the SSP files, built from fmus/ into a session folder; under
    pytest-xdist (the suite's default, pyproject.toml) one folder shared by the workers, built
    by the first under :func:`~uvms_fmu.app.system.ensure_built`'s lock while the others wait."""
    from uvms_fmu.app.system import ensure_built

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # the run's folder, common to the workers
    d = root / "uvms_fmus"
    ensure_built(d)
    return d
