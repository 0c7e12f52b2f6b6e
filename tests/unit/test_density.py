"""Density as input (soil_fmu.density): the settling friction found by bisection over cached
settlings gives the bulk packing fraction asked for, or the request is refused with the range."""

from dataclasses import replace

import pytest

from sandframe_common.errors import ConfigError
from soil_fmu.config import SoilConfig, apply_preset
from soil_fmu.density import MU_LOOSEST, bulk_packing_fraction, density_range, with_density
from soil_fmu.model import SoilModel
from tests.deposits import SMALL_SOIL, small_deposit


@pytest.fixture(scope="module")
def deposit():
    return small_deposit()


@pytest.fixture(scope="module")
def span(deposit):
    return density_range(deposit)


def test_the_range_runs_from_the_high_friction_to_the_frictionless_preparation(deposit, span):
    assert span["packing_fraction_min"] < span["packing_fraction_max"] - 0.02
    assert span["packing_fraction_max"] == bulk_packing_fraction(apply_preset(deposit, "dense"))
    assert span["void_ratio_max"] == pytest.approx(
        (1 - span["packing_fraction_min"]) / span["packing_fraction_min"]
    )


def test_a_target_inside_the_range_is_reached_within_the_tolerance(deposit, span):
    target = 0.4 * span["packing_fraction_min"] + 0.6 * span["packing_fraction_max"]
    found, record = with_density(deposit, packing_fraction_target=target)
    assert 0.0 < found.settle_friction < MU_LOOSEST
    assert bulk_packing_fraction(found) == pytest.approx(target, abs=0.005)
    assert record["reached_packing_fraction"] == bulk_packing_fraction(found)
    # every settling tried is in the record, and the same request again settles nothing new
    again, record2 = with_density(deposit, packing_fraction_target=target)
    assert again == found and record2["settlings"] == record["settlings"]


def test_relative_density_spans_the_loosest_and_densest_preparations(deposit, span):
    _, loose = with_density(deposit, relative_density=0.0)
    _, dense = with_density(deposit, relative_density=1.0)
    assert loose["settle_friction"] == MU_LOOSEST and dense["settle_friction"] == 0.0
    _, mid = with_density(deposit, relative_density=0.5)
    e = (1 - mid["reached_packing_fraction"]) / mid["reached_packing_fraction"]
    expected_e = span["void_ratio_max"] - 0.5 * (span["void_ratio_max"] - span["void_ratio_min"])
    assert 1 / (1 + e) == pytest.approx(1 / (1 + expected_e), abs=0.005)


def test_a_density_these_grains_cannot_reach_is_refused_with_the_range(deposit, span):
    with pytest.raises(ConfigError, match="these grains reach bulk packing fractions 0.7"):
        with_density(deposit, packing_fraction_target=span["packing_fraction_max"] + 0.02)
    with pytest.raises(ConfigError, match="not allowed together"):
        SoilConfig.from_parameters({**SMALL_SOIL, "packing_fraction": 0.8, "relative_density": 0.5})
    with pytest.raises(ConfigError, match="0 <= D_r <= 1"):
        SoilConfig.from_parameters({**SMALL_SOIL, "relative_density": 1.5})
    with pytest.raises(ConfigError, match="hexagonal crystal"):
        SoilConfig.from_parameters({**SMALL_SOIL, "packing_fraction": 0.95})


def test_the_soil_model_settles_to_the_target_and_says_how(deposit, span):
    target = 0.5 * (span["packing_fraction_min"] + span["packing_fraction_max"])
    model = SoilModel(SoilConfig.from_parameters({**SMALL_SOIL, "packing_fraction": target}))
    state = model.deposit_state
    assert state["packing_fraction"] == pytest.approx(target, abs=0.005)
    assert state["density_target"]["target_packing_fraction"] == target
    assert state["settle_friction"] == state["density_target"]["settle_friction"]
    plain = SoilModel(SoilConfig.from_parameters(SMALL_SOIL))
    assert "density_target" not in plain.deposit_state
    assert replace(model.config.deposit, settle_friction=0.0) == plain.config.deposit


def test_the_settling_friction_can_be_asked_for_directly():
    assert SoilConfig.from_parameters(SMALL_SOIL).deposit.settle_friction == 0.0  # the dense preset's
    assert SoilConfig.from_parameters({**SMALL_SOIL, "preset": "loose"}).deposit.settle_friction == 0.4
    cfg = SoilConfig.from_parameters({**SMALL_SOIL, "preset": "loose", "settle_friction": 0.25})
    assert cfg.deposit.settle_friction == 0.25
    with pytest.raises(ConfigError, match="settle_friction"):
        SoilConfig.from_parameters({**SMALL_SOIL, "settle_friction": -0.5})


def test_a_deposit_too_thin_for_a_bulk_window_is_refused_naming_why(tmp_path, monkeypatch):
    # 60 grains in a 1 m wide column settle about two diameters high: the bulk window (3
    # diameters inside the base and the surface) is empty, and the refusal read "packing
    # fractions nan to nan"
    from soil_fmu.config import Deposit, default_layers

    monkeypatch.setenv("SANDFRAME_CACHE", str(tmp_path))
    thin = Deposit(width_m=1.0, layers=default_layers(n_layers=1, n_grains=60, height_m=0.05, width_m=1.0))
    with pytest.raises(
        ConfigError, match=r"a density target needs a bulk to measure: .* at least 7 diameters"
    ):
        with_density(thin, packing_fraction_target=0.8)
