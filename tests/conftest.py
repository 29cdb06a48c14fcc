"""Shared fixtures: the default parameter set and its models."""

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
    """The three UVMS FMUs and the SSP files, built from fmus/ into a session folder."""
    from uvms_fmu.app.system import build_all

    d = tmp_path_factory.mktemp("uvms_fmus")
    build_all(d)
    return d
