"""The exported scene in third-party engines: ecos (SSP, its CLI) and OSP libcosim (libcosimpy).

Both engines step with a fixed-step Jacobi master: every FMU steps from the values at t_k,
and a connected output reaches its input for the next step. So they are compared with our
master's Jacobi order on the same scene and h. The frame and soil are the same code on the
same inputs, but the engines count time in integer nanoseconds, so their t_k and h differ
from ours by an ulp now and then, and a granular contact network amplifies such a
perturbation: in our own master, changing t_k by one ulp at 6 of 50 steps moves the surface
signal by 8.6e-9 of its peak after 50 steps (benchmarks/clock_sensitivity.py); libcosim's
clock moved it by 1.7e-6. Hence the tolerance: 1e-5 of the signal's peak over 50 steps.
ecos also writes its CSV with 6 decimals (another 6e-7 absolute).
"""

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from master.cosim.run import run_cosim
from master.cosim.scene import plan_from_dict
from master.cosim.ssp import export_ssp
from tests.deposits import SMALL_SOIL

SOIL = SMALL_SOIL
# Peak bedrock acceleration 1.6 m/s2 < g: no grain leaves the deposit. With lift-off and
# impacts the granular response is chaotic, and a different floating-point environment in
# the engine's threads (seen: identical to 1e-12 until the first landing, 1e-8 after it,
# growing) makes round-off comparisons meaningless.
SCENE = {
    "run": {"duration_s": 0.05, "step_s": 1e-3, "order": "jacobi"},
    "soil": SOIL,
    "bedrock": {"kind": "displacement", "amplitude": 1e-4, "frequency_hz": 20.0},
    "structure": {"storey_crack_depth_ratios": 0.6},
}


@pytest.fixture(scope="module")
def ours():
    res = run_cosim(plan_from_dict(SCENE, name="tp"))
    assert res.complete, res.message
    return res


def ecos_binary():
    try:
        import ecospy
    except (ImportError, OSError):  # OSError: its library needs Debian's libtbb12
        return None
    exe = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not exe.exists():
        return None
    exe.chmod(exe.stat().st_mode | 0o111)
    missing = subprocess.run(["ldd", str(exe)], capture_output=True, text=True).stdout
    return None if "not found" in missing else exe


def test_ecos_runs_the_exported_ssp(ours, tmp_path):
    exe = ecos_binary()
    if exe is None:
        pytest.skip("ecos not available (pip install ecospy; it needs Debian's libtbb12)")
    ssp = export_ssp(plan_from_dict(SCENE, name="tp"), tmp_path / "tp.ssp")
    # No `sandframe fmu-env`: the FMUs' shim loads the Python they were built with.
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    proc = subprocess.run(
        [
            str(exe),
            "simulate",
            "--path",
            str(ssp),
            "--stepSize",
            "0.001",
            "--stopTime",
            "0.05",
            "--noParallel",
            "--parameterSet",
            "scene",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = list(csv.reader(open(tmp_path / "tp.csv")))
    head = [h.strip() for h in rows[0]]
    # Every row as long as the header: String parameters are written unquoted, so a list
    # parameter holding commas once shifted every later column (the soil's looked like zeros).
    assert all(len(r) == len(head) for r in rows[1:])
    for column, ours_name in (
        ("frame::node4.acceleration[REAL]", "node4.acceleration"),
        ("soil::surface_acceleration[REAL]", "surface_acceleration"),
        ("soil::bedrock_acceleration[REAL]", "bedrock_acceleration"),
    ):
        col = head.index(column)
        theirs = np.array([float(r[col]) for r in rows[1:]])
        # ecos logs the state at the start of each step (t = 0 .. 0.049): our samples 0 .. n-1.
        ref = ours.signals[ours_name][: theirs.size]
        np.testing.assert_allclose(
            theirs, ref, rtol=0, atol=6e-7 + 1e-5 * np.max(np.abs(ref)), err_msg=column
        )
        assert np.max(np.abs(theirs)) > 0.5


def test_libcosim_runs_both_fmus(ours):
    pytest.importorskip("libcosimpy", reason="OSP libcosim not installed (pip install libcosimpy)")
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    from master.fmu.build import FRAME, ensure_fmu
    from master.fmu.build import SOIL as SOIL_SPEC

    soil_p, frame_p = str(ensure_fmu(SOIL_SPEC)), str(ensure_fmu(FRAME))
    vs = {v.name: v.valueReference for v in read_model_description(soil_p).modelVariables}
    vf = {v.name: v.valueReference for v in read_model_description(frame_p).modelVariables}
    ex = CosimExecution.from_step_size(step_size=1_000_000)  # ns
    si = ex.add_local_slave(CosimLocalSlave(fmu_path=soil_p, instance_name="soil"))
    fi = ex.add_local_slave(CosimLocalSlave(fmu_path=frame_p, instance_name="frame"))
    ex.real_initial_value(si, vs["width_m"], SOIL["width_m"])
    ex.integer_initial_value(si, vs["n_layers"], SOIL["n_layers"])
    ex.integer_initial_value(si, vs["n_grains"], SOIL["n_grains"])
    ex.real_initial_value(si, vs["deposit_height_m"], SOIL["deposit_height_m"])
    ex.real_initial_value(si, vs["amplitude"], 1e-4)
    ex.string_initial_value(fi, vf["storey_crack_depth_ratios"], "0.6")
    ex.connect_real_variables(si, vs["surface_acceleration"], fi, vf["base_acceleration"])
    obs = CosimObserver.create_time_series()
    ex.add_observer(obs)
    obs.start_time_series(fi, vf["node4.acceleration"], CosimVariableType.REAL)
    obs.start_time_series(si, vs["surface_acceleration"], CosimVariableType.REAL)
    ex.simulate_until(target_time=50_000_000)
    _, _, frame = obs.time_series_real_samples(fi, vf["node4.acceleration"], from_step=0, sample_count=60)
    _, _, surface = obs.time_series_real_samples(si, vs["surface_acceleration"], from_step=0, sample_count=60)
    n = len(frame)
    assert n >= 50
    for theirs, key in ((surface, "surface_acceleration"), (frame, "node4.acceleration")):
        ref = ours.signals[key][:n]
        np.testing.assert_allclose(theirs, ref, rtol=0, atol=1e-5 * np.max(np.abs(ref)))
    # Up to the first steps, before any perturbation can grow, it is round-off.
    np.testing.assert_allclose(surface[:8], ours.signals["surface_acceleration"][:8], rtol=1e-9, atol=1e-12)


def test_export_refuses_a_scene_without_soil():
    from master.cosim.scene import SceneError

    with pytest.raises(SceneError, match="export-ssp needs a scene with \\[soil\\]"):
        export_ssp(plan_from_dict({"structure": {}}), Path("/tmp/never.ssp"))


def test_the_ssp_carries_each_components_parameters_as_an_ssv_file_too(tmp_path):
    # SSP engines that read parameter sets from files (OMSimulator, libcosim) take the scene's
    # values from resources/<component>.ssv, bound by source; the inline set stays for ecos.
    import xml.etree.ElementTree as ET
    import zipfile

    ssp = export_ssp(plan_from_dict(SCENE, name="tp"), tmp_path / "tp.ssp")
    ns = {
        "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
        "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    }
    with zipfile.ZipFile(ssp) as zf:
        ssd = ET.fromstring(zf.read("SystemStructure.ssd"))
        for comp in ssd.iter(f"{{{ns['ssd']}}}Component"):
            name = comp.get("name")
            sources = [
                b.get("source") for b in comp.iter(f"{{{ns['ssd']}}}ParameterBinding") if b.get("source")
            ]
            assert sources == [f"resources/{name}.ssv"]
            inline = {p.get("name"): ET.tostring(p) for p in comp.iter(f"{{{ns['ssv']}}}Parameter")}
            ssv = ET.fromstring(zf.read(sources[0]))
            from_file = {p.get("name"): ET.tostring(p) for p in ssv.iter(f"{{{ns['ssv']}}}Parameter")}
            assert from_file == inline and inline  # the same values, none lost
    assert "n_grains" in {
        p.get("name")
        for p in ET.fromstring(zipfile.ZipFile(ssp).read("resources/soil.ssv")).iter(
            f"{{{ns['ssv']}}}Parameter"
        )
    }
