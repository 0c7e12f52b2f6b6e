"""The test deposits, declared once: a 240-grain two-layer column, 0.25 m wide and 0.3 m
high (it settles in a few seconds and is cached per test session), in every form a test
needs - FMU parameters, a scene's [soil] table, fmpy's command-line pairs, core configs."""

from dataclasses import replace

from soil_fmu.config import Deposit, Excitation, Numerics, Outputs, SoilConfig, default_layers

WIDTH = 0.25
SMALL_SOIL = {"width_m": WIDTH, "n_layers": 2, "n_grains": 240, "deposit_height_m": 0.3}


def soil_table(**changes) -> str:
    """The small deposit as a scene's [soil] table (TOML), with ``changes`` applied."""
    values = {**SMALL_SOIL, **changes}
    return "[soil]\n" + "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in values.items())


def fmpy_start_values(**changes) -> list[str]:
    """The small deposit as fmpy's ``--start-values`` name/value pairs."""
    return [str(x) for kv in {**SMALL_SOIL, **changes}.items() for x in kv]


def small_deposit(n_grains=240, height=0.3, n_layers=2, **layer_kw):
    """The small deposit as the soil core's Deposit (layers from the default preset)."""
    return Deposit(
        width_m=WIDTH,
        layers=default_layers(
            n_layers=n_layers, n_grains=n_grains, height_m=height, width_m=WIDTH, **layer_kw
        ),
    )


def small_config(excitation=None, numerics=None, outputs=None, **deposit_kw):
    """A SoilConfig over :func:`small_deposit`."""
    return SoilConfig(
        deposit=small_deposit(**deposit_kw),
        excitation=excitation or Excitation(),
        numerics=numerics or Numerics(),
        outputs=outputs or Outputs(),
    )


__all__ = [
    "SMALL_SOIL", "WIDTH", "soil_table", "fmpy_start_values", "small_config", "small_deposit", "replace",
    "Excitation", "Numerics", "Outputs",
]  # fmt: skip
