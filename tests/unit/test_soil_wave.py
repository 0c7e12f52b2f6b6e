"""Wave speed from a pulse's travel time against the constrained modulus from a static load.

Dynamic: a one-period sine of base acceleration (1.5 m/s2, below g, 3 ms) sends a velocity
bump up the column; its travel time from the base to the surface band gives c_pulse.
Static (independent): a small extra body force (gravity + dg) compresses the column; for a
uniform column under a uniform body force the surface settles by u = rho dg H^2 / (2 M),
so M = rho dg H^2 / (2 u) and c_static = sqrt(M / rho), rho the bulk density.
Tolerance 15 %: the pulse is dispersed by the grain scale (the column is ~60 grains tall),
its peak is timed to one step of 0.1 ms, and the contact network is not uniform with depth.
"""

import math

import numpy as np
import pytest

from soil_fmu import kernels as K
from soil_fmu.config import Deposit, Excitation, SoilConfig, apply_preset, default_layers
from soil_fmu.model import SoilModel

W, H_TARGET, N = 0.15, 1.0, 600


def column(excitation):
    dep = apply_preset(
        Deposit(width_m=W, layers=default_layers(n_layers=2, n_grains=N, height_m=H_TARGET, width_m=W)),
        "dense",
    )
    return SoilModel(SoilConfig(deposit=dep, excitation=excitation))


def pulse_speed():
    period, amp = 3e-3, 1.5
    t = np.linspace(0.0, period, 61)
    a = amp * np.sin(2 * np.pi * t / period)
    # one pulse, then the base at rest: a record padded with zero acceleration after its end
    pulse = Excitation(
        kind="record", record_time_s=tuple(t), record_acceleration_m_s2=tuple(a), record_pad=True
    )
    model = column(pulse)
    h = 1e-4
    v_surf, v_base = [], []
    for k in range(400):
        model.advance(k * h, h)
        v_surf.append(model.surface_velocity)
        v_base.append(model.bedrock_velocity)
    v_surf, v_base = np.array(v_surf), np.array(v_base)
    k_base = int(np.argmax(v_base))
    k_surf = int(np.argmax(v_surf))
    band_y = float(np.mean(model.system.pos[model.group == 0, 1]))
    return band_y / ((k_surf - k_base) * h), model


def static_speed(model):
    s = model.system
    dg = 0.05 * s.gravity
    band = model.group == 0
    dt = model.dt_s

    def settle(g):
        s.gravity = g
        s.compute_forces(dt)
        for _ in range(60):
            s.run(2000, 0.0, dt, K.MOTION_CONSTANT_ACCELERATION, local_damping=0.3, check_energy=False)
        return float(np.mean(s.pos[band, 1]))

    model.reset()
    g0 = s.gravity
    y0 = settle(g0)
    y1 = settle(g0 + dg)
    s.gravity = g0
    height = model.surface_height_m
    rho = float(np.sum(s.mass)) / (W * height)
    modulus = rho * dg * height**2 / (2.0 * (y0 - y1))
    return math.sqrt(modulus / rho)


def test_pulse_speed_matches_static_constrained_modulus():
    c_pulse, model = pulse_speed()
    c_static = static_speed(model)
    assert c_pulse == pytest.approx(c_static, rel=0.15)
