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
    """The three UVMS FMUs and the SSP files, built from fmus/ into a session folder."""
    import fcntl

    from uvms_fmu.app.system import build_all

    if os.environ.get("PYTEST_XDIST_WORKER"):
        # under pytest-xdist (the suite's default, pyproject.toml): one build shared by the
        # workers, in the run's common temporary folder, the first worker building it under a lock
        root = tmp_path_factory.getbasetemp().parent
        d = root / "uvms_fmus"
        with open(root / "uvms_fmus.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not (d / "built.ok").exists():
                d.mkdir(exist_ok=True)
                build_all(d)
                (d / "built.ok").write_text("built\n")
        return d
    d = tmp_path_factory.mktemp("uvms_fmus")
    build_all(d)
    return d
