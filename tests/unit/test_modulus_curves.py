"""Modulus reduction from a study's members: G_max paired by seed, statistics over seeds, the
sand curves beside them."""

import json

import numpy as np
import pytest

from master.studies.modulus import curves, reference_curves, table, write


def member(seed, amp, g, strain, damping=0.01):
    metrics = {
        "interval1_shear_strain": strain,
        "interval1_secant_shear_modulus_pa": g,
        "interval1_damping_ratio": damping,
        "interval1_mean_effective_stress_pa": 4000.0,
    }
    return {"status": "ok", "seed": seed, "point": {"bedrock_x.amplitude": amp}, "metrics": metrics}


def test_gmax_is_each_seeds_own_smallest_amplitude_modulus():
    # two packings, one stiffer; each halves its modulus at the larger amplitude
    recs = [member(1, 0.1, 2e7, 1e-6), member(1, 1.0, 1e7, 2e-5, 0.05),
            member(2, 0.1, 3e7, 1e-6), member(2, 1.0, 1.5e7, 1.5e-5, 0.07)]  # fmt: skip
    out = curves(recs)
    rows = out["intervals"][0]["rows"]
    assert rows[0]["g_over_gmax"]["mean"] == 1.0
    # paired by seed: exactly 0.5 with no spread (not 1.25e7 / 2.5e7 by chance)
    assert rows[1]["g_over_gmax"]["mean"] == pytest.approx(0.5) and rows[1]["g_over_gmax"]["sd"] == 0.0
    assert rows[1]["damping"]["mean"] == pytest.approx(0.06)
    assert rows[1]["strain"]["mean"] == pytest.approx(1.75e-5)
    assert "| 1 | 4.00 | 1 | 2 | 1.75e-05 | 0.500" in table(out)


def test_a_study_without_loops_is_refused_by_name():
    from sandframe_common.errors import ConfigError

    with pytest.raises(ConfigError, match="hold no stress-strain loops"):
        curves([{"status": "ok", "seed": 1, "point": {"bedrock_x.amplitude": 1.0}, "metrics": {}}])
    with pytest.raises(ConfigError, match="vary no bedrock_x.amplitude"):
        curves([{"status": "ok", "seed": 1, "point": {"soil.seed": 1}, "metrics": {}}])


def test_the_sand_curves_are_pystratas_published_ones():
    pytest.importorskip("pystrata", reason="the crosscheck extra is not installed")
    ref = reference_curves([5.0, 100.0], strains=[1e-6, 1e-4, 1e-3])
    low, high = ref["darendeli"]
    # more confinement, a more linear sand (Darendeli's reference strain grows with stress)
    assert np.all(np.asarray(high["g_over_gmax"]) >= np.asarray(low["g_over_gmax"]))
    assert ref["seed_idriss_sand"]["mod_reduc_mean"][0] == pytest.approx(1.0)
    assert ref["seed_idriss_sand"]["damping_mean"][-1] > ref["seed_idriss_sand"]["damping_lower"][0]


def test_write_makes_the_table_json_and_plot(tmp_path):
    folder = tmp_path / "study" / "members"
    folder.mkdir(parents=True)
    for k, rec in enumerate([member(1, 0.1, 2e7, 1e-6), member(1, 1.0, 1e7, 2e-5)]):
        (folder / f"m{k}.json").write_text(json.dumps(rec))
    (folder / "damaged.json").write_text("{not json")
    out = write(tmp_path / "study")
    assert (tmp_path / "study" / "modulus.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "study" / "modulus.json").read_text())["seeds"] == [1]
    assert out["intervals"][0]["rows"][1]["n"] == 1
