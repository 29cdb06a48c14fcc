"""Shared fixtures: the default parameter set and its models."""
import numpy as np
import pytest

from uvms_fmu.params import load_parameters
from uvms_fmu.reference import UVMSModel


@pytest.fixture(scope="session")
def params():
    return load_parameters()


@pytest.fixture(scope="session")
def model(params):
    return UVMSModel.from_parameters(params)


@pytest.fixture
def rng():
    return np.random.default_rng(20190701)
