"""Hard cases through the master: finite, bounded results or a clear refusal before running."""

import math

import numpy as np
import pytest
import scipy.linalg

from master.cosim.monolithic import run_monolithic
from master.cosim.run import run_cosim
from master.cosim.scene import plan_from_dict
from soil_fmu.config import ConfigError, Excitation
from soil_fmu.model import SoilModel
from tests.deposits import small_config


def frame_plan(step_s, duration_s, **structure):
    return plan_from_dict({"run": {"duration_s": duration_s, "step_s": step_s}, "structure": structure})


def damaged_frame_frequencies_hz() -> np.ndarray:
    """The paper's four-storey frame with a/h = 0.6 in every storey, assembled here: floor masses
    95, 90, 90, 90 t; each storey two 0.6 x 0.6 m columns 3 m long (E A / L each) in series with
    the crack's spring (eq 8, tested against its energy integral in test_crack.py); a clamped
    chain, K tridiagonal; f = sqrt(eig(K, M)) / 2 pi."""
    from frame_fmu.config import PAPER_YOUNGS_MODULUS_PA
    from frame_fmu.crack import crack_spring_stiffness

    e, area, depth = PAPER_YOUNGS_MODULUS_PA, 0.36, 0.6
    k_column = e * area / 3.0
    k_crack = crack_spring_stiffness(e, area, depth, 0.2, 0.6)
    k = 2.0 / (1.0 / k_column + 1.0 / k_crack)
    stiffness = k * (2 * np.eye(4) - np.eye(4, k=1) - np.eye(4, k=-1))
    stiffness[3, 3] = k  # the top floor has no storey above it
    mass = np.diag([95e3, 90e3, 90e3, 90e3])
    return np.sqrt(scipy.linalg.eigh(stiffness, mass, eigvals_only=True)) / (2 * math.pi)


@pytest.mark.parametrize("which", ["shortest", "longest"])
def test_communication_step_ten_times_a_structure_period(which, tmp_path):
    # Damaged frame: periods 1/10.5 s .. 1/56.8 s. Newmark is unconditionally stable, so a step
    # of 10 periods must stay bounded: by the static response to the peak base acceleration
    # times the dynamic amplification bound 1/(2 zeta) = 10 (5 % damping).
    freqs = damaged_frame_frequencies_hz()
    f = {"shortest": freqs[-1], "longest": freqs[0]}[which]
    h = 10.0 / f
    res = run_cosim(frame_plan(h, 40 * h, storey_crack_depth_ratios=0.6), fmu_dir=tmp_path)
    assert res.complete, res.message
    # the FMU's own modal analysis finds the frame assembled above (eigensolvers agree to ~1e-12)
    np.testing.assert_allclose(res.info["frequencies_hz"]["structure"], freqs, rtol=1e-9)
    d = res.signals["node4.displacement"]
    assert np.all(np.isfinite(d))
    w1 = 2 * math.pi * freqs[0]
    bound = 10 * (4e-4 * (2 * math.pi * 20) ** 2) / w1**2 * 4  # 4: participation of a 4-DOF chain
    assert np.max(np.abs(d)) < bound


def test_dem_1000x_stiffer_and_100x_softer_adapt_the_step():
    # The stiffness is the hard part, not the grain count: 60 grains (7 across, 8 high) settle
    # the 1000x stiffer column's 31x more steps in about 8 s (240 grains took 3 minutes).
    base = SoilModel(small_config(n_grains=60))
    stiff = SoilModel(small_config(n_grains=60, k_n=1.2e9, k_s=9.6e8))
    soft = SoilModel(small_config(n_grains=60, k_n=1.2e4, k_s=9.6e3))
    # dt ~ 1/sqrt(k) from the contact period: sqrt(1000) and sqrt(100).
    assert stiff.dt_s == pytest.approx(base.dt_s / math.sqrt(1000), rel=1e-6)
    assert soft.dt_s == pytest.approx(base.dt_s * 10, rel=1e-6)
    peak_overlap = {}
    for name, model in (("base", base), ("stiff", stiff), ("soft", soft)):
        weight = float(np.sum(model.system.mass)) * 9.81
        assert model.base_force == pytest.approx(weight, rel=1e-3)  # settled: the base carries it
        overlaps = []
        for k in range(20):
            model.advance(k * 1e-3, 1e-3)
            overlaps.append(model.max_overlap_ratio)
        assert np.all(np.isfinite(model.system.pos))
        peak_overlap[name] = max(overlaps)
    # The impulsive start's impacts set the overlaps: about v / omega_contact, so ~ 1/sqrt(k)
    # (measured 36x less and 34x more). Bounded well inside the 0.5 guard either way.
    assert peak_overlap["stiff"] < peak_overlap["base"] / 10 < peak_overlap["soft"] / 100
    assert peak_overlap["soft"] < 0.2


def test_record_with_a_spike_runs_and_nan_is_refused_with_its_index():
    t = np.linspace(0.0, 0.1, 101)  # the record covers the 100 steps run on it
    a = np.zeros_like(t)
    a[30] = 50.0  # a 5 g spike of one sample
    model = SoilModel(
        small_config(
            excitation=Excitation(kind="record", record_time_s=tuple(t), record_acceleration_m_s2=tuple(a))
        )
    )
    for k in range(100):
        model.advance(k * 1e-3, 1e-3)
    assert np.isfinite(model.surface_acceleration)
    a[57] = float("nan")
    with pytest.raises(ConfigError, match=r"record sample 57 = nan m/s2 is not allowed"):
        Excitation(kind="record", record_time_s=tuple(t), record_acceleration_m_s2=tuple(a))


@pytest.mark.slow
def test_long_run_energy_stays_bounded():
    # 30 s of 20 Hz shaking on a small deposit: the grains' kinetic energy must not grow
    # without bound (no numerical heating). Bound: a steady state, the last 10 s no more
    # energetic on average than 2x the 10 s-20 s window.
    model = SoilModel(small_config(n_grains=120, height=0.2, outputs=None))
    h = 1e-3
    ke = []
    for k in range(30000):
        model.advance(k * h, h)
        if k % 50 == 0:
            ke.append(model.system.kinetic_energy())
    ke = np.array(ke)
    n = ke.size
    assert np.all(np.isfinite(ke))
    assert ke[2 * n // 3 :].mean() < 2.0 * ke[n // 3 : 2 * n // 3].mean()


def test_monolithic_refuses_bad_structure_before_running():
    plan = frame_plan(1e-3, 0.01, storey_crack_depth_ratios=0.3, damping_mode_j=9)
    with pytest.raises(ValueError, match=r"damping.mode_j = 9 .* 1 <= mode <= 4"):
        run_monolithic(plan)
