"""Build each FMU once per test session, in a temporary folder."""

import pytest

from master.fmu.build import FRAME, SOIL, build_fmu


@pytest.fixture(scope="session")
def frame_fmu_path(tmp_path_factory):
    return build_fmu(FRAME, tmp_path_factory.mktemp("fmus") / "CrackedFrame.fmu")


@pytest.fixture(scope="session")
def soil_fmu_path(tmp_path_factory):
    return build_fmu(SOIL, tmp_path_factory.mktemp("fmus") / "SoilDeposit.fmu")
