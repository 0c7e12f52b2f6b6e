"""Modal analysis and Rayleigh damping of the chains against closed forms."""

import math

import numpy as np
import pytest

from frame_fmu.config import ColumnConfig, Damping, FrameConfig, Storey, StructureConfig
from frame_fmu.model import FrameModel
from frame_fmu.structure import assemble_stiffness, column_chain, modes, rayleigh_coefficients
from master.cosim.scene import SceneError, plan_from_dict
from sandframe_common.errors import ConfigError


def bar_frequency_hz(mode: int, cfg: ColumnConfig) -> float:
    # Clamped-free continuous bar: f_k = (2k - 1) c / (4 L), c = sqrt(E / rho).
    c = math.sqrt(cfg.section.youngs_modulus_pa / cfg.density_kg_m3)
    return (2 * mode - 1) * c / (4.0 * cfg.length_m)


def test_lumped_bar_frequencies_converge_to_continuous_bar():
    errors = []
    for n in (10, 20, 40, 80, 160):
        cfg = ColumnConfig(n_elements=n)
        chain = column_chain(cfg)
        omega, _ = modes(assemble_stiffness(chain.element_stiffness_n_m), chain.mass_kg)
        f = omega[:3] / (2 * math.pi)
        errors.append([abs(f[k] / bar_frequency_hz(k + 1, cfg) - 1.0) for k in range(3)])
    errors = np.array(errors)
    # Error falls every refinement for each of the first three modes, and is small at N = 160.
    assert np.all(np.diff(errors, axis=0) < 0.0)
    assert errors[-1, 0] < 5e-3
    # The paper's m/N at every node (eq 15) overloads the tip by m/(2N): first order in 1/N.
    observed_order = np.log2(errors[-2, 0] / errors[-1, 0])
    assert 0.8 < observed_order < 1.2


def test_single_storey_frequency():
    # One storey: omega = sqrt(k / m), k = n_columns E A / h.
    storey = Storey(floor_mass_kg=95_000.0)
    model = FrameModel(StructureConfig(kind="frame", frame=FrameConfig(storeys=(storey,))))
    k = 2 * storey.section.youngs_modulus_pa * storey.section.area_m2 / storey.height_m
    assert model.modal.frequency_hz[0] == pytest.approx(math.sqrt(k / 95_000.0) / (2 * math.pi), rel=1e-12)


def test_modal_rayleigh_meets_ratio_on_both_modes():
    model = FrameModel(StructureConfig())
    omega = 2 * math.pi * model.modal.frequency_hz
    phi = model.modal.shapes
    modal_c = phi.T @ model.damping @ phi  # mass-normalised shapes: diag = 2 zeta omega
    zeta = np.diag(modal_c) / (2 * omega)
    assert zeta[0] == pytest.approx(0.05, rel=1e-10)
    assert zeta[1] == pytest.approx(0.05, rel=1e-10)
    # Off-diagonal of a Rayleigh matrix vanishes in modal coordinates.
    assert np.max(np.abs(modal_c - np.diag(np.diag(modal_c)))) < 1e-8 * np.max(np.abs(modal_c))


def test_paper_frame_defaults():
    model = FrameModel(StructureConfig())
    assert model.n_dof == 4
    np.testing.assert_array_equal(model.chain.mass_kg, [95_000, 90_000, 90_000, 90_000])
    np.testing.assert_allclose(model.chain.height_m, [3, 6, 9, 12])


def test_damaged_frame_is_softer():
    intact = FrameModel(StructureConfig())
    damaged = FrameModel(
        StructureConfig(
            frame=FrameConfig(
                storeys=tuple(
                    Storey(floor_mass_kg=m, crack_depth_ratio=0.6) for m in (95e3, 90e3, 90e3, 90e3)
                )
            )
        )
    )
    assert np.all(damaged.modal.frequency_hz < intact.modal.frequency_hz)


def test_damping_mode_beyond_structure_is_refused():
    with pytest.raises(ConfigError, match=r"damping.mode_j = 3 .* 1 <= mode <= 2"):
        FrameModel(
            StructureConfig(kind="column", column=ColumnConfig(n_elements=2), damping=Damping(mode_j=3))
        )


def test_single_mode_structure_gets_ratio_on_its_mode():
    b_m, b_k = rayleigh_coefficients(Damping(ratio=0.05), np.array([20.0]))
    assert b_m / (2 * 20.0) + b_k * 20.0 / 2 == pytest.approx(0.05, rel=1e-14)


def test_extreme_section_is_refused_not_an_eigenvalue_failure():
    from frame_fmu.config import StructureConfig

    with pytest.raises(ConfigError, match=r"^section_depth_m = 1e\+200 .* \(0, 100\] m"):
        StructureConfig.from_parameters({"section_depth_m": 1e200})


def test_tiny_internal_step_is_refused_before_running():
    with pytest.raises(SceneError, match=r"max_internal_step_s = 1e-12 .* 0 .* or a step in \[1e-07, 10\] s"):
        plan_from_dict({"structure": {"max_internal_step_s": 1e-12}})
    with pytest.raises(SceneError, match=r"asks for 1000000 Newmark steps per step; expected at most 100000"):
        plan_from_dict({"run": {"step_s": 0.1}, "structure": {"max_internal_step_s": 1e-7}})
