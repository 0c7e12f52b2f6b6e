"""Small deposits shared by the soil tests (a few hundred grains)."""

from dataclasses import replace

from soil_fmu.config import Deposit, Excitation, Numerics, Outputs, SoilConfig, default_layers

WIDTH = 0.25


def small_deposit(n_grains=240, height=0.3, n_layers=2, **layer_kw):
    return Deposit(
        width_m=WIDTH,
        layers=default_layers(
            n_layers=n_layers, n_grains=n_grains, height_m=height, width_m=WIDTH, **layer_kw
        ),
    )


def small_config(excitation=None, numerics=None, outputs=None, **deposit_kw):
    return SoilConfig(
        deposit=small_deposit(**deposit_kw),
        excitation=excitation or Excitation(),
        numerics=numerics or Numerics(),
        outputs=outputs or Outputs(),
    )


__all__ = ["small_config", "small_deposit", "replace", "Excitation", "Numerics", "Outputs"]
