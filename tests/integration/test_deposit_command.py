"""`sandframe deposit SCENE` end to end on a small deposit: the white-noise test and the pulse
through the soil FMU, the two independent P-wave velocities, the files."""

import json

import pytest

from master.cli import main
from tests.deposits import soil_table


@pytest.mark.slow  # two soil runs end to end (about 15 s from a cold cache): .ci/run runs it
def test_the_deposit_command_identifies_a_small_column_two_ways(tmp_path, capsys):
    scene = tmp_path / "small.toml"
    scene.write_text("[run]\nstep_s = 1e-3\n\n" + soil_table())
    out = tmp_path / "dep"
    rc = main(["deposit", str(scene), "--duration", "2", "--resolution", "2", "--out", str(out), "--quiet"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "f1 = " in text and "pulse travel time" in text
    result = json.loads((out / "deposit.json").read_text())
    ident, pulse = result["identification"], result["pulse"]
    assert result["white_noise"]["small_strain"] is True
    assert 20.0 < ident["f1_hz"] < 400.0
    # two independent ways to the P-wave velocity: the quarter-wave resonance and travel time
    assert pulse["v_p_m_s"] == pytest.approx(ident["v_p_from_4Hf1_m_s"], rel=0.15)
    assert ident["continuum_fit"]["rms_log10_ratio"] < 0.15
    assert (out / "deposit.png").stat().st_size > 10_000
    assert result["deposit"]["packing_fraction"] > 0.7
    # the ring-down after the noise: one decaying mode at f1 (its log envelope a line), whose
    # damping the 2 Hz bins cannot resolve as a half-power band
    decay = ident["free_decay"]
    assert decay["r2"] > 0.99 and decay["cycles"] >= 10
    assert decay["frequency_hz"] == pytest.approx(ident["f1_hz"], rel=0.05)
    assert 1e-3 < decay["damping_ratio"] < 0.2
    assert "ring-down after the noise: damping" in text


def test_the_deposit_command_refuses_a_scene_without_soil_and_a_band_above_nyquist(tmp_path, capsys):
    scene = tmp_path / "frame.toml"
    scene.write_text("[structure]\nstructure_kind = 'frame'\n")
    assert main(["deposit", str(scene), "--out", str(tmp_path / "x")]) == 2
    assert "has no [soil]" in capsys.readouterr().err
    soil = tmp_path / "soil.toml"
    soil.write_text("[run]\nstep_s = 1e-3\n\n" + soil_table())
    assert main(["deposit", str(soil), "--band-high", "800", "--out", str(tmp_path / "y")]) == 2
    assert "Nyquist" in capsys.readouterr().err


def test_a_full_disk_while_pinning_the_fmu_names_the_copy_and_leaves_no_half_fmu(tmp_path, monkeypatch):
    # `sandframe deposit --out` on a full disk named the project's own fmus/SoilDeposit.fmu and
    # left half an FMU in the output folder
    import errno
    import shutil

    from master.studies.deposit import _pin_soil_fmu

    def full_disk(src, dst):
        with open(dst, "wb") as fh:
            fh.write(b"PK\x03\x04 half")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(shutil, "copyfile", full_disk)
    out = tmp_path / "dep"
    with pytest.raises(OSError) as caught:
        _pin_soil_fmu(out)
    assert caught.value.filename == str(out / "fmus" / "SoilDeposit.fmu")
    assert "(nothing written)" in caught.value.strerror
    assert list((out / "fmus").iterdir()) == []


def test_the_deposit_command_checks_its_test_not_the_scenes_own_run(tmp_path, capsys):
    # The scene's own [run] (2000 s of 20 000 grains: far over run.max_grain_steps) is not
    # what `sandframe deposit` runs; the command went on to refuse the scene for it. Here the
    # test itself is then refused for a reason of its own (a band above Nyquist), which shows
    # the scene's run was not the one checked.
    scene = tmp_path / "big.toml"
    scene.write_text("[run]\nduration_s = 2000.0\noutput_interval_steps = 1000\n[soil]\nn_grains = 20000\n")
    assert main(["deposit", str(scene), "--band-high", "600", "--out", str(tmp_path / "d"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "grain-steps" not in err and "--band-high = 600 Hz is not allowed" in err


@pytest.mark.slow  # six soil runs end to end (about 25 s): .ci/run runs it
def test_the_deposit_command_identifies_the_shear_column_three_ways(tmp_path, capsys):
    scene = tmp_path / "small.toml"
    scene.write_text("[run]\nstep_s = 1e-3\n\n" + soil_table(n_layers=4))
    out = tmp_path / "dep"
    rc = main(["deposit", str(scene), "--direction", "x", "--duration", "2", "--resolution", "2", "--out",
               str(out), "--quiet"])  # fmt: skip
    assert rc == 0
    text = capsys.readouterr().out
    assert text.splitlines()[1] == "horizontal (SH waves):" and "v_s three ways" in text
    result = json.loads((out / "deposit.json").read_text())
    assert result["direction"] == "x" and "v_p_from_4Hf1_m_s" not in result["identification"]
    ways = result["shear_wave_velocity"]
    # the long-wave velocities (the quarter-wave resonance, the static tilt) agree closely
    assert ways["from_static_tilt_m_s"] == pytest.approx(ways["from_4Hf1_m_s"], rel=0.10)
    assert ways["within_10_percent"] == (ways["spread"] <= 0.10)
    assert ways["within_10_percent"] or "travels slower" in ways.get("note", "")
    static = result["static"]
    assert static["base_strain"] == pytest.approx(5e-6, rel=1e-6) and static["shape_misfit"] < 0.2
    p = result["p_waves"]
    assert 0.4 < p["v_s_over_v_p"] < 1.0  # shear waves are the slower
    # pystrata's linear SH column with the DEM's density, static v_s profile and ring-down damping
    # predicts the DEM's own transfer function at a shear strain under 1e-5
    pytest.importorskip("pystrata", reason="the crosscheck extra is not installed")
    ps = result["pystrata"]
    assert ps["shear_strain"]["peak"] <= 1e-5
    assert ps["frequencies"] and all(m["within_5_percent"] for m in ps["frequencies"])
    assert ps["peak_h1"]["inside"]
    assert (out / "deposit_pystrata.png").stat().st_size > 10_000
    assert result["identification"]["shear_modulus_from_4Hf1_pa"] == pytest.approx(
        result["identification"]["density_kg_m3"] * ways["from_4Hf1_m_s"] ** 2, rel=1e-9
    )
