"""Every artefact the documentation's validation and performance pages cite, and the one
command that makes each again.

    python tools/regenerate_results.py --list                 # names, minutes, what each is
    python tools/regenerate_results.py reproduce-seeds-paper  # one (or several) by name
    python tools/regenerate_results.py --all                  # every one: many hours on 2 cores

Each result lives in ``docs/results/<name>/`` with a ``manifest.json``: what it is, the
commands that made it, the code version (``git describe``), the machine (CPU, cores) and the
date. A result is made in a scratch folder and moves into place only when every command of it
succeeded, so an interrupted or failed regeneration leaves the committed one as it was.
"""

import argparse
import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS_DIR = ROOT / "docs" / "results"


@dataclass(frozen=True)
class Artefact:
    """One result: what it shows, the commands (``{out}`` is its folder), its main file and
    about how many minutes it takes on 2 cores with the deposits cached."""

    what: str
    commands: tuple[str, ...]
    main: str
    minutes: float


def _study(scene: str, *after: str) -> tuple[str, ...]:
    """A study's commands: run it, keep its tables and figures (not the members' raw series)."""
    folder = "{out}/study/" + Path(scene).stem + "-study"
    return (
        f"sandframe study {scene} --quiet --out {{out}}/study",
        *after,
        f"cp {folder}/*.csv {folder}/*.json {folder}/*.png {{out}}/ 2>/dev/null; rm -rf {{out}}/study",
    )


ARTEFACTS = {
    "default-run": Artefact(
        "the default scene's run folder: the figures of Getting started",
        (
            "sandframe run default --quiet --out {out}/runs",
            "mv {out}/runs/default-*/* {out}/ && rm -r {out}/runs",
        ),
        "summary.json",
        1,
    ),
    "reproduce": Artefact(
        "the paper's examples, one packing sample each, with the figures",
        ("sandframe reproduce --out {out}",),
        "reproduce.md",
        7,
    ),
    "reproduce-seeds-paper": Artefact(
        "the paper's trend table over 8 packing seeds (4000 grains)",
        ("sandframe reproduce --seeds 8 --out {out}", "rm -r {out}/runs"),
        "reproduce-seeds.md",
        10,
    ),
    "reproduce-seeds": Artefact(
        "the trend table over 8 seeds of the quick 400-grain deposit",
        ("sandframe reproduce --quick --seeds 8 --out {out}", "rm -r {out}/runs"),
        "reproduce-seeds.md",
        4,
    ),
    "reproduce-horizontal": Artefact(
        "the paper's questions shaken sideways (0.02 g at 20 Hz), 8 packing seeds, beside the vertical table",
        (
            "cp docs/results/reproduce-seeds-paper/reproduce-seeds.json {out}/",
            "sandframe reproduce --direction horizontal --seeds 8 --quiet --out {out}",
            "rm -r {out}/runs",
        ),
        "reproduce-horizontal.md",
        15,
    ),
    "deposit-shear-presets": Artefact(
        "each preset's deposit shaken sideways on the virtual shaking table: SH f1, v_s, damping",
        tuple(
            f"sandframe deposit example3_{p} --direction x --quiet --out {{out}}/{p} && "
            f"rm -rf {{out}}/{p}/fmus {{out}}/{p}/example3_* {{out}}/{p}/*.csv"
            for p in ("dense", "medium", "loose")
        ),
        "dense/deposit.json",
        12,
    ),
    "horizontal-level": Artefact(
        "the horizontal reproduce table's input level: each preset's shear strain at 0.01-0.05 g, 2 seeds",
        ("python tools/horizontal_level.py --out {out}",),
        "level.md",
        12,
    ),
    "record-two-component": Artefact(
        "the shipped two-component synthetic record through the dense deposit into the damaged frame",
        (
            "sandframe run record_two_component --quiet --out {out}/runs",
            "mv {out}/runs/record_two_component-*/* {out}/ && rm -r {out}/runs {out}/results.csv",
            "python tools/sway_table.py {out} > {out}/sway.md",
        ),
        "summary.json",
        2,
    ),
    "record-sway-bedrock": Artefact(
        "the synthetic H1 record alone into the intact and the damaged frame, no soil",
        (
            "sandframe run record_sway_bedrock --quiet --out {out}/runs",
            "mv {out}/runs/record_sway_bedrock-*/* {out}/ && rm -r {out}/runs {out}/results.csv",
            "python tools/sway_table.py {out} > {out}/sway.md",
        ),
        "sway.md",
        1,
    ),
    "sway-cost": Artefact(
        "what swaying costs the structure: a Newmark step axial, in sway and both, core and FMU",
        ("python benchmarks/bench_sway.py --repeats 5 > {out}/bench_sway.txt",),
        "bench_sway.txt",
        3,
    ),
    "reproduce-seeds-paper-8000": Artefact(
        "the trend table at 8000 grains of the same sand, 8 seeds",
        ("sandframe reproduce --seeds 8 --grains 8000 --out {out}", "rm -r {out}/runs"),
        "reproduce-seeds.md",
        35,
    ),
    "reproduce-seeds-paper-16000-8": Artefact(
        "the trend table at 16 000 grains of the same sand, 8 seeds",
        ("sandframe reproduce --seeds 8 --grains 16000 --out {out}", "rm -r {out}/runs"),
        "reproduce-seeds.md",
        150,
    ),
    "deposit": Artefact(
        "the presets and the site_response deposit on the virtual shaking table; the presets' density",
        (
            "sandframe deposit site_response --quiet --out {out}/site_response",
            "sandframe deposit example3_dense --duration 16 --resolution 0.5 --quiet "
            "--out {out}/example3_dense",
            "sandframe deposit example3_medium --duration 16 --resolution 0.5 --quiet "
            "--out {out}/example3_medium",
            "sandframe deposit example3_loose --duration 16 --resolution 0.5 --quiet "
            "--out {out}/example3_loose",
            "python tools/preset_density.py --seeds 8 --out {out}",
        ),
        "site_response/deposit.json",
        45,
    ),
    "site-response": Artefact(
        "the site_response scene's run: transfer function, spectra, depth profile",
        (
            "sandframe run site_response --quiet --out {out}/runs",
            "mv {out}/runs/site_response-*/* {out}/ && rm -r {out}/runs",
        ),
        "summary.json",
        1,
    ),
    "micromechanics": Artefact(
        "friction, stiffness and restitution -> density, coordination, v_p, damping (400 grains)",
        _study(
            "micromechanics",
            "python tools/micromechanics_map.py {out}/study/micromechanics-study --out {out}/map.png --table",
        ),
        "map.png",
        25,
    ),
    "micromechanics-paper": Artefact(
        "the same map on the paper's 4000-grain deposit",
        _study(
            "micromechanics_paper",
            "python tools/micromechanics_map.py {out}/study/micromechanics_paper-study --out {out}/map.png "
            "--table",
        ),
        "map.png",
        80,
    ),
    "step-evidence": Artefact(
        "the DEM step: the paper's run at five steps over 8 seeds, paired by seed",
        _study(
            "step_evidence",
            "python tools/paired_table.py {out}/study/step_evidence-study --out {out}/paired.md",
        ),
        "paired.md",
        120,
    ),
    "accuracy-example2_frame_surface": Artefact(
        "error against cost for each accuracy knob on the paper's run (0.3 s)",
        (
            "sandframe accuracy example2_frame_surface --duration 0.3 --out {out}",
            "mv {out}/accuracy-example2_frame_surface/* {out}/ "
            "&& rmdir {out}/accuracy-example2_frame_surface",
        ),
        "accuracy.md",
        10,
    ),
    "accuracy-seeds": Artefact(
        "every accuracy ladder of the default scene over 8 seeds, paired by seed",
        ("sandframe accuracy default --seeds 8 --out {out}",),
        "accuracy-default/accuracy-seeds.md",
        8,
    ),
    "grain-refinement": Artefact(
        "grain-count refinement of the same sand, 8 seeds",
        _study(
            "grain_refinement",
            "python tools/compare_member_tables.py {out}/study/grain_refinement-study > {out}/rows.md",
        ),
        "rows.md",
        150,
    ),
    "grain-refinement-band": Artefact(
        "grain refinement with the surface band held at one thickness",
        _study(
            "grain_refinement_band",
            "python tools/compare_member_tables.py {out}/study/grain_refinement_band-study > {out}/rows.md",
        ),
        "rows.md",
        150,
    ),
    "grain-refinement-literal-16000": Artefact(
        "the literal 16 000-grain row (k as given), 8 seeds",
        _study("{out}/scene.toml"),
        "rows-against-4000.md",
        75,
    ),
    "refinement-check": Artefact(
        "refinement check in the DEM: n_grains and the stiffness reference radius",
        _study("refinement_check"),
        "stats.csv",
        60,
    ),
    "deposit-shear": Artefact(
        "the site_response deposit shaken sideways on the virtual shaking table: v_s three ways, against "
        "pystrata, beside the vertical test",
        (
            "sandframe deposit site_response_shear --direction x --duration 8 --band-high 400 --quiet "
            "--out {out}",
            # the test runs' folders, the pinned FMU and the records: deposit.json holds what they gave
            "cd {out} && rm -rf fmus site_response_shear-* *.csv",
        ),
        "deposit.json",
        2,
    ),
    "base-contact": Artefact(
        "the frictional plane against the rough base under horizontal shaking: slip, f1, peak, damping",
        ("python tools/base_contact_evidence.py --out {out}",),
        "base_contact.md",
        1,
    ),
    "modulus-reduction": Artefact(
        "G/G_max and damping against shear strain over 8 seeds, with Darendeli and Seed-Idriss",
        _study(
            "modulus_reduction",
            "python tools/modulus_curves.py {out}/study/modulus_reduction-study",
            "cp {out}/study/modulus_reduction-study/modulus.md {out}/",
        ),  # fmt: skip
        "modulus.md",
        2,
    ),
    "presets-standing": Artefact(
        "the presets under their small-strain test over 8 seeds: density, D_r, surface settlement",
        _study(
            "presets_standing",
            "python tools/presets_standing.py {out}/study/presets_standing-study --out {out}",
        ),  # fmt: skip
        "presets_standing.md",
        40,
    ),
    "bench": Artefact(
        "DEM grain-steps per second beside LAMMPS, FMU overhead, study throughput",
        (
            "sandframe bench --out {out}",
            "python benchmarks/bench_study.py --duration 0.3 --repeats 3 --out {out}",
        ),
        "bench.md",
        15,
    ),
}


def code_version() -> str:
    """``git describe --always`` of the checkout, ``-dirty`` when a tracked file outside
    docs/results differs from it (the results being regenerated do not make the code dirty)."""
    try:
        run = {"cwd": ROOT, "capture_output": True, "text": True, "check": True}
        version = subprocess.run(["git", "describe", "--always"], **run).stdout.strip()
        changed = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)docs/results"],
            **run,
        ).stdout.strip()
        return version + ("-dirty" if changed else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"


def machine() -> str:
    """The CPU model and core count, as a person reads them (the CPU as the seeded tables
    record it: master.studies.reproduce.machine)."""
    from master.studies.reproduce import machine as table_machine

    return f"{table_machine()['cpu']}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def write_manifest(name: str, folder: Path, provenance: dict) -> Path:
    """manifest.json of ``folder``: what, commands, main file, and ``provenance`` (code
    version, machine, date)."""
    art = ARTEFACTS[name]
    text = json.dumps(
        {
            "name": name,
            "what": art.what,
            "regenerate": f"python tools/regenerate_results.py {name}",
            "commands": list(art.commands),
            "main": art.main,
            **provenance,
        },
        indent=2,
    )
    path = folder / "manifest.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(text + "\n")
    os.replace(tmp, path)
    return path


def regenerate(name: str) -> Path:
    """Run one artefact's commands into a scratch folder, then put it in place whole."""
    art = ARTEFACTS[name]
    final = RESULTS_DIR / name
    scratch = Path(tempfile.mkdtemp(prefix=f"{name}-", dir=RESULTS_DIR))
    scratch.chmod(0o755)  # a result folder as any other (mkdtemp makes it private)
    try:
        # inputs a result keeps beside its outputs (a scene of its own) come along
        for keep in ("scene.toml",):
            if (final / keep).is_file():
                shutil.copy2(final / keep, scratch / keep)
        # the commands of this Python's environment: its `sandframe` and its `python`
        bin_dir = str(Path(sys.executable).parent)
        env = {**os.environ, "PATH": bin_dir + os.pathsep + os.environ.get("PATH", "")}
        for command in art.commands:
            line = command.format(out=scratch)
            print(f"[{name}] {line}", file=sys.stderr, flush=True)
            subprocess.run(line, shell=True, cwd=ROOT, check=True, env=env)
        write_manifest(name, scratch, {
            "code_version": code_version(), "machine": machine(),
            "date": datetime.now(UTC).strftime("%Y-%m-%d"),
        })  # fmt: skip
        old = final.with_name(final.name + ".old")
        if final.exists():
            final.rename(old)
        scratch.rename(final)
        shutil.rmtree(old, ignore_errors=True)
        return final
    except BaseException:
        shutil.rmtree(scratch, ignore_errors=True)
        raise


def _stop(signum, frame):
    """SIGTERM (kill, timeout, a scheduler) stops as Ctrl-C does: the scratch folder is removed."""
    raise KeyboardInterrupt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*", help="results to make again (see --list)")
    ap.add_argument("--all", action="store_true", help="every result (many hours)")
    ap.add_argument("--list", action="store_true", help="list the results and stop")
    args = ap.parse_args(argv)
    if args.list:
        for name, art in ARTEFACTS.items():
            print(f"{name:<34} ~{art.minutes:>4g} min  {art.what}")
        return 0
    signal.signal(signal.SIGTERM, _stop)
    names = list(ARTEFACTS) if args.all else args.names
    unknown = [n for n in names if n not in ARTEFACTS]
    if unknown or not names:
        ap.error(f"unknown result {unknown[0]!r}; see --list" if unknown else "name a result, or --all")
    for name in names:
        try:
            print(f"{name}: {regenerate(name)}")
        except subprocess.CalledProcessError as err:
            print(f"{name}: not regenerated, the committed one is unchanged ({err.cmd!r} exited "
                  f"{err.returncode})", file=sys.stderr)  # fmt: skip
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
