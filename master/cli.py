"""The ``sandframe`` command line: argparse and dispatch; the work lives in the sub-packages."""

import argparse
import math
import signal
import sys
from pathlib import Path

from master.cosim.checkpoint import KEEP as KEEP_CHECKPOINTS
from master.output.folder import RUNS
from sandframe_common.errors import (
    ConfigError,
    SandframeError,
    SandframeWarning,
    format_warnings_for_the_command_line,
)


# -- argument types: a bad flag value is refused by argparse with the flag, the value and the range
def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected a finite number")
    return value


def positive(text: str) -> float:
    """A finite number > 0."""
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected a number > 0")
    return value


def nonnegative(text: str) -> float:
    """A finite number >= 0."""
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected a number >= 0")
    return value


def fraction(text: str) -> float:
    """'1%' or '0.01': a fraction in (0, 1)."""
    value = _number(text[:-1]) / 100.0 if text.endswith("%") else _number(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not allowed: expected a fraction in (0, 1), e.g. 1% or 0.01"
        )
    return value


def damping_ratio(text: str) -> float:
    """A damping ratio in [0, 1)."""
    value = _number(text)
    if not 0.0 <= value < 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected a damping ratio 0 <= zeta < 1")
    return value


def count(lo: int, hi: int | None = None):
    """An integer in [lo, hi]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < lo or (hi is not None and value > hi):
            allowed = f"{lo} <= n <= {hi}" if hi is not None else f"n >= {lo}"
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected an integer {allowed}")
        return value

    return parse


def cmd_build_fmus(args) -> int:
    """`sandframe build-fmus`: build the FMUs (both, or those named) into fmus/ or --out."""
    from master import api

    for path in api.build_fmus(args.which, out=args.out, frame_output_nodes=args.frame_output_nodes):
        print(f"built {path}")
    return 0


def cmd_info(args) -> int:
    """`sandframe info FMU`: the FMU's variables with causality, type, unit and start value."""
    from master import api

    header, rows = api.fmu_info(args.fmu)
    print(header)
    w = max(len(r[1]) for r in rows)
    for causality, name, typ, unit, start, desc in rows:
        print(f"  {causality:<10} {name:<{w}} {typ:<8} {unit:<6} {start:<14} {desc}")
    return 0


def _report_run(result) -> int:
    """Print a finished run's summary lines; the exit code (0, 1, or 130/143 interrupted)."""
    from master.cosim.interrupt import Interrupt

    info = result.summary
    print(f"wrote {result.run_dir}")
    for key in (
        "dem_dt_s",
        "n_grains",
        "mass_model",
        "settled_height_m",
        "frequencies_hz",
        "amplification_peak_surface_over_bedrock",
        "resumed_from_t_s",
        "wall_s",
    ):
        if key in info:
            print(f"  {key}: {info[key]}")
    if info.get("deposit"):
        from master.analysis.deposit import describe_deposit

        print(f"  deposit: {describe_deposit(info['deposit'])}")
    for sig, peak in info["peak"].items():
        print(f"  peak |{sig}| = {peak:.6g}" if peak is not None else f"  peak |{sig}| = (not finite)")
    if not result.complete:
        print(f"sandframe: run incomplete: {result.message}", file=sys.stderr)
        return Interrupt.exit_code() if result.interrupted else 1
    return 0


def _announce(plan) -> None:
    fmus = [n for n, on in (("SoilDeposit", plan.soil), ("CrackedFrame", plan.structure)) if on is not None]
    print(
        f"scene {plan.name}: {plan.duration_s} s at h = {plan.step_s} s ({plan.order}), "
        f"FMUs: {', '.join(fmus)}",
        file=sys.stderr,
    )


def cmd_run(args) -> int:
    """`sandframe run SCENE`: one scene through the FMUs (or --monolithic) into a fresh run folder."""
    import warnings

    from master import api

    with warnings.catch_warnings(record=True) as caught:  # printed after the scene's line
        warnings.simplefilter("always", SandframeWarning)
        plan = api.load_scene(args.scene)
    _announce(plan)
    for w in caught:
        warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    result = api.run(
        plan, monolithic=args.monolithic, progress=not args.quiet, out=args.out, plots=not args.no_plots,
        checkpoint_every_s=args.checkpoint_every, keep_checkpoints=args.keep_checkpoints,
    )  # fmt: skip
    return _report_run(result)


def cmd_resume(args) -> int:
    """`sandframe resume RUN_DIR`: continue a checkpointed run from its last checkpoint."""
    from master import api
    from master.output.folder import read_scene_for_resume

    read_scene_for_resume(Path(args.run_dir))  # a folder that cannot be resumed is refused first
    print(f"sandframe: resuming {args.run_dir}", file=sys.stderr)
    return _report_run(api.resume(args.run_dir, progress=not args.quiet, plots=not args.no_plots))


def _seeds_where(args) -> dict:
    """Where a seeded command's runs go: the API's workers / client / serial."""
    return {"workers": args.workers, "client": args.scheduler, "serial": args.serial}


def cmd_reproduce(args) -> int:
    """`sandframe reproduce`: the paper's examples as a trend table (one run, or --seeds N)."""
    from master import api

    if args.merge:
        if args.seeds is not None:
            raise ConfigError(
                "reproduce: --merge joins tables already made and runs nothing: give it without --seeds"
            )
        out = api.merge_reproduce(args.merge, args.out)
        print(api.reproduce_markdown(out))
        print(f"wrote {args.out}/reproduce-seeds.md and reproduce-seeds.json (seeds {out['seed_list']})")
        return 0
    if args.direction == "horizontal":
        if args.ramp_cycles or args.steady_from is not None:
            raise ConfigError("reproduce: --ramp-cycles and --steady-from are for the vertical table (the "
                              "horizontal input has its own 2-cycle ramp)")  # fmt: skip
        out = api.reproduce(args.out, seeds=args.seeds, first_seed=args.first_seed, quick=args.quick,
                            duration_s=args.duration, grains=args.grains, direction="horizontal",
                            progress=not args.quiet, **_seeds_where(args))  # fmt: skip
        print(api.reproduce_markdown(out))
        print(f"wrote {args.out}/reproduce-horizontal.md and reproduce-horizontal.json")
        return 0
    if args.first_seed != 1 and args.seeds is None:
        raise ConfigError("reproduce: --first-seed is for --seeds N (the seeds FIRST .. FIRST + N - 1)")
    if args.seeds is not None and args.ramp_cycles:
        raise ConfigError("reproduce: --ramp-cycles is for the single run; --seeds runs the paper's start")
    where = _seeds_where(args) if args.seeds is not None else {}
    out = api.reproduce(
        args.out, seeds=args.seeds, first_seed=args.first_seed, quick=args.quick, duration_s=args.duration,
        steady_from_s=args.steady_from, grains=args.grains, ramp_cycles=args.ramp_cycles,
        progress=not args.quiet, **where,
    )  # fmt: skip
    print(api.reproduce_markdown(out))
    if args.seeds is not None:
        print(f"wrote {args.out}/reproduce-seeds.md and reproduce-seeds.json")
    else:
        print(f"wrote {args.out}/reproduce.md, reproduce.json and PNG plots")
    return 0


def cmd_fmu_env(args) -> int:
    """`sandframe fmu-env`: the environment a non-Python FMI host needs for our FMUs."""
    from master import api
    from master.fmu.env import shell_lines

    env = api.fmu_environment()
    if args.shell:
        print(shell_lines(env))
    else:
        print("FMUs built with the shim (the default where a C compiler is present) need no environment")
        print("in any host. Built without it, a non-Python FMI host needs this one:")
        for k, v in env.items():
            print(f"  {k}={v}")
        print('(`sandframe fmu-env --shell` prints export lines: eval "$(sandframe fmu-env --shell)")')
    return 0


def cmd_export_ssp(args) -> int:
    """`sandframe export-ssp SCENE -o FILE`: the scene as an SSP 1.0 package."""
    from master import api

    print(f"wrote {api.export_ssp(args.scene, args.output)}")
    return 0


def cmd_accuracy(args) -> int:
    """`sandframe accuracy SCENE`: error against cost over each accuracy knob's ladder."""
    from master import api

    where = _seeds_where(args) if args.seeds is not None else {}
    out = api.accuracy(
        args.scene, out=args.out, seeds=args.seeds, duration_s=args.duration, target=args.target,
        progress=not args.quiet, **where,
    )  # fmt: skip
    name = "accuracy-seeds" if args.seeds is not None else "accuracy"
    print((out / f"{name}.md").read_text())
    also = "accuracy-seeds.json" if args.seeds is not None else "accuracy.json, pareto.png"
    print(f"wrote {out}/{name}.md, {also}")
    return 0


def cmd_bench(args) -> int:
    """`sandframe bench`: DEM grain-steps per second, FMU overhead and LAMMPS side by side."""
    from master import api

    out = api.bench(args.out, progress=not args.quiet)
    print(api.bench_markdown(out))
    print(f"wrote {args.out}/bench.md and bench.json")
    return 0


def cmd_study(args) -> int:
    """`sandframe study SCENE`: the scene's [study] members, on Dask or serially."""
    from master import api
    from master.cosim.interrupt import Interrupt

    if sum(bool(x) for x in (args.serial, args.scheduler, args.workers)) > 1:
        raise ConfigError("--serial, --scheduler and --workers exclude each other: pick one")
    result = api.study(
        args.scene, workers=args.workers, client=args.scheduler, serial=args.serial, out=args.out,
        progress=not args.quiet, retry_failed=args.retry_failed, plots=not args.no_plots,
    )  # fmt: skip
    stats = result.stats
    c = stats["members"]
    print(f"wrote {result.out_dir}: {c['ok']} ok, {c['failed']} failed, {c['lost']} lost, "
          f"{c['pending'] + c['interrupted']} not run")  # fmt: skip
    for p in stats["points"]:
        label = ", ".join(f"{k}={v}" for k, v in p["point"].items()) or "(base scene)"
        parts = []
        for metric in ("amplification_peak", "amplification_peak_x", "top_peak_displacement_m"):
            s = p["metrics"].get(metric)
            if s and s["mean"] is not None:
                ci = f" +- {s['half_width']:.3g}" if s["half_width"] is not None else ""
                parts.append(f"{metric} {s['mean']:.4g}{ci} (n={s['n']})")
        none = "no finished member" if not p.get("ok") else "(its metrics: stats.csv)"
        print(f"  {label}: " + ("; ".join(parts) or none))
    if stats["interrupted"]:
        print("sandframe: study interrupted; the same command continues it", file=sys.stderr)
        return Interrupt.exit_code()
    return 0 if stats["complete"] else 1


def cmd_deposit(args) -> int:
    """`sandframe deposit SCENE`: the deposit's small-strain properties, identified as on a shaking table."""
    from master import api
    from master.cosim.scene import resolve
    from master.output.folder import default_folder
    from master.studies.deposit import summary_lines

    # the scene as the API takes it (its [run] is not the test's), named for the default folder
    out = Path(args.out) if args.out else default_folder(f"deposit-{resolve(args.scene).stem}")
    if args.band_low >= args.band_high:
        raise ConfigError(
            f"--band-low = {args.band_low:g} Hz is not allowed: expected below "
            f"--band-high = {args.band_high:g} Hz"
        )
    result = api.deposit(
        args.scene, out=out, duration_s=args.duration, rms_m_s2=args.rms,
        band=(args.band_low, args.band_high),
        resolution_hz=args.resolution, seed=args.noise_seed, progress=not args.quiet,
        ring_down_s=args.ring_down, direction=args.direction,
    )  # fmt: skip
    print(f"wrote {out / 'deposit.json'} and {out / 'deposit.png'}")
    for line in summary_lines(result):
        print(line)
    return 0


def cmd_report(args) -> int:
    """`sandframe report RUN_DIR`: a finished run's site response computed again from its files."""
    from master import api
    from master.analysis.site import COHERENCE_MIN, PEAK_KEY

    run_dir = Path(args.run_dir)
    site, pngs = api.report(run_dir, damping=args.damping, smoothing_b=args.smoothing_b)
    tf, rs, ar = site["transfer_function"], site["response_spectrum"], site["arias"]
    print(f"{run_dir}:")
    print(f"  transfer function |H1| peak {tf[f'peak_amplitude_{PEAK_KEY}']:.3g} at "
          f"{tf[f'peak_frequency_hz_{PEAK_KEY}']:.3g} Hz (where coherence > {COHERENCE_MIN})")  # fmt: skip
    print(f"  {rs['damping']:.0%}-damped PSA ratio surface/bedrock: peak {rs['peak_psa_ratio']:.3g} at "
          f"T = {rs['period_of_peak_psa_ratio_s']:.3g} s")  # fmt: skip
    for where in ("bedrock", "surface"):
        a = ar[where]
        print(f"  Arias intensity {where}: {a['arias_m_s']:.4g} m/s, significant duration (5-95 %) "
              f"{a['significant_duration_s']:.3g} s")  # fmt: skip
    profile = site.get("depth_profile")
    if profile is not None:
        print("  depth profile (whole run): " + ", ".join(
            f"{p['point']} {p['peak_acceleration_m_s2']:.3g} m/s2" for p in profile["points"]
            if p["peak_acceleration_m_s2"] is not None))  # fmt: skip
        strains = [f"{L['layer']}: {L['peak_strain']:.3g}" for L in profile["layers"] if "peak_strain" in L]
        if strains:
            print("  peak vertical strain per layer (bottom first): " + ", ".join(strains))
    print(f"wrote {run_dir / 'summary.json'} (site_response) and " + ", ".join(map(str, pngs)))
    return 0


def cmd_identify(args) -> int:
    """`sandframe identify`: storey crack depth ratios from natural frequencies (given or from a run)."""
    from master import api

    result = api.identify(
        frequencies=args.frequencies, run=args.run, scene=args.scene, modes=args.modes,
        output_only=args.output_only, excitation_hz=args.excitation_hz, nperseg=args.nperseg,
        noise=args.noise, uniform=args.uniform, bootstrap=args.bootstrap, true=args.true, out=args.out,
        direction=args.direction, crack_position=args.crack_position,
    )  # fmt: skip
    estimate = result["estimate"]
    if estimate is not None:
        how = f"{estimate['method']}, resolution {estimate['resolution_hz']:.3g} Hz"
        freqs = ", ".join(f"{f:.3f}" for f in estimate["frequencies_hz"])
        print(f"frequencies from {args.run} ({how}): {freqs} Hz")
    for line in result["identifiability"]:
        print(f"  {line}")
    if args.out:
        print(f"wrote {' and '.join(result['written'])}")
    return 0


def cmd_scenes(args) -> int:
    """`sandframe scenes`: the shipped scenes with their one-line descriptions."""
    from master import api

    for name, text in api.shipped_scenes():
        print(f"  {name:<24} {text}")
    return 0


def _add_seed_arguments(p, seeds_help: str) -> None:
    """--seeds and where the seeded runs go (--workers / --scheduler / --serial)."""
    p.add_argument("--seeds", type=count(2, 1000), help=seeds_help)
    p.add_argument(
        "--workers", type=count(1), help="with --seeds: local worker processes (default: one per core)"
    )
    p.add_argument("--scheduler", help="with --seeds: address of an existing Dask scheduler")
    p.add_argument(
        "--serial", action="store_true", help="with --seeds: one run after another in this process"
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sandframe command."""
    parser = argparse.ArgumentParser(prog="sandframe", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build-fmus", help="build the FMUs (into fmus/ of a checkout, else the user cache)")
    # No `choices` here: argparse (3.11) rejects an empty nargs="*" list against them.
    p.add_argument("which", nargs="*", metavar="FMU", help="CrackedFrame and/or SoilDeposit (default: both)")
    p.add_argument("--out", help="output folder (default: fmus/ of a checkout, else $SANDFRAME_CACHE/fmus)")
    p.add_argument(
        "--frame-output-nodes",
        type=int,
        help="output nodes of the frame FMU (default 4; "
        "the last is the top). The master expects 4: use another count for other tools",
    )
    p.set_defaults(func=cmd_build_fmus)

    p = sub.add_parser("run", help="run a scene (default: the quick default scene)")
    p.add_argument("scene", nargs="?", help="a scene file or the name of a shipped scene")
    p.add_argument("--out", default=str(RUNS), help="parent folder of the run folder (default: runs/)")
    p.add_argument("--monolithic", action="store_true", help="run the physics in-process, without FMI")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--checkpoint-every",
        type=positive,
        metavar="S",
        help="write the FMUs' states and the recording every S simulated seconds (see `resume`)",
    )
    p.add_argument(
        "--keep-checkpoints",
        type=count(0),
        default=KEEP_CHECKPOINTS,
        metavar="N",
        help=f"keep the newest N checkpoints (default {KEEP_CHECKPOINTS}; 0: all, e.g. to fork from any)",
    )
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("resume", help="continue a run stopped after a checkpoint (--checkpoint-every)")
    p.add_argument("run_dir")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_resume)

    p = sub.add_parser("study", help="a scene's [study]: members over seeds and parameters, on Dask")
    p.add_argument("scene", help="a scene file with a [study] section, or a shipped scene's name")
    p.add_argument(
        "--out", default=str(RUNS), help="parent of the study folder <scene>-study (default: runs/)"
    )
    p.add_argument("--workers", type=count(1), help="local cluster worker processes (default: one per core)")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--serial", action="store_true", help="run the members one after another in this process")
    p.add_argument("--retry-failed", action="store_true", help="run failed members again too")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=cmd_study)

    p = sub.add_parser(
        "deposit",
        help="a scene's deposit identified on a virtual shaking table: f1..f3, damping, v_p and M "
        "(vertical) or v_s and G (--direction x)",
    )
    p.add_argument("scene", help="a scene with [soil] (name or file): its deposit is tested")
    p.add_argument("--duration", type=positive, default=8.0, help="white-noise test length [s] (default 8)")
    p.add_argument(
        "--rms",
        type=positive,
        default=None,
        help="white-noise RMS base acceleration [m/s2] (0.05 vertically, 0.01 horizontally: the SH column is "
        "linear at smaller strains)",
    )
    p.add_argument("--band-low", type=positive, default=2.0, help="lowest frequency of the noise [Hz] (2)")
    p.add_argument(
        "--band-high", type=positive, default=200.0, help="highest frequency of the noise [Hz] (200)"
    )
    p.add_argument("--resolution", type=positive, default=1.0, help="frequency resolution of H1 [Hz] (1)")
    p.add_argument("--noise-seed", type=count(0), default=1, help="seed of the white noise (1)")
    p.add_argument(
        "--ring-down", type=nonnegative, default=1.0,
        help="the base at rest this long after the noise [s]: f1's damping from the ring-down (1; 0: none)",
    )  # fmt: skip
    p.add_argument(
        "--direction", choices=("y", "x"), default="y",
        help="y: shaken vertically (P waves, the paper's; default); x: horizontally (SH waves: v_s from f1, "
        "from a pulse and from a static test with gravity tilted, G = rho v_s^2)",
    )  # fmt: skip
    p.add_argument("--out", help="output folder (default runs/deposit-SCENE-TIME)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=cmd_deposit)

    p = sub.add_parser("report", help="site-response outputs of a finished run, recomputed from its files")
    p.add_argument("run_dir")
    p.add_argument(
        "--damping", type=damping_ratio, default=0.05, help="damping ratio of the response spectra"
    )
    p.add_argument("--smoothing-b", type=positive, help="Konno-Ohmachi bandwidth for the transfer function")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser(
        "identify", help="storey crack depth ratios from natural frequencies (given or from a run)"
    )
    p.add_argument(
        "--frequencies", type=float, nargs="+", metavar="F", help="natural frequencies [Hz], lowest first"
    )
    p.add_argument("--run", help="a run folder whose floor accelerations give the frequencies")
    p.add_argument(
        "--modes", type=count(1, 50), default=2, help="with --run: how many modes to estimate (default 2)"
    )
    p.add_argument(
        "--output-only", action="store_true", help="with --run: peak picking without the base signal"
    )
    p.add_argument(
        "--excitation-hz", type=positive, help="with --output-only: the input frequency to leave out"
    )
    p.add_argument(
        "--nperseg", type=count(8), help="with --run: Welch segment length (default: a quarter record)"
    )
    p.add_argument("--scene", help="a scene whose [structure] is the frame (default: the paper's frame)")
    p.add_argument(
        "--noise", type=fraction, default=0.01, help="frequency uncertainty, relative (default 1%%)"
    )
    p.add_argument("--uniform", action="store_true", help="one a/h for every storey")
    p.add_argument(
        "--bootstrap",
        type=count(0, 100_000),
        default=0,
        help="also a parametric bootstrap of this many draws",
    )
    p.add_argument(
        "--true", type=float, nargs="+", metavar="A_H", help="known storey a/h, bottom first, to compare with"
    )
    p.add_argument(
        "--direction",
        choices=("vertical", "horizontal"),
        default="vertical",
        help="vertical: axial frequencies -> a/h (default); horizontal: sway frequencies -> storey "
        "stiffnesses, then crack depth at --crack-position, with a bootstrap CI",
    )
    p.add_argument(
        "--crack-position",
        type=float,
        metavar="XI",
        help="with --direction horizontal: where the cracks sit along the columns, 0 = base .. 1 = top "
        "(default: the scene's storey_crack_positions, else 0)",
    )
    p.add_argument("--out", help="write the result as JSON here, and the plot beside it (.png)")
    p.set_defaults(func=cmd_identify)

    p = sub.add_parser("reproduce", help="the paper's examples, as a table against its reported trends")
    p.add_argument("--out", default=str(RUNS / "reproduce"), help="output folder (default: runs/reproduce)")
    p.add_argument("--quick", action="store_true", help="a 400-grain deposit and 0.5 s (a smoke run)")
    p.add_argument("--duration", type=positive, help="simulated time [s] (default 3 s, quick 0.5 s)")
    p.add_argument(
        "--direction",
        choices=("vertical", "horizontal"),
        default="vertical",
        help="vertical: the paper's base motion (default); horizontal: the same structures on the same "
        "sand shaken sideways (0.02 g at 20 Hz), printed beside the vertical table of --out",
    )
    p.add_argument(
        "--ramp-cycles",
        type=count(0, 1000),
        default=0,
        help="cosine ramp of the bedrock over N cycles (default 0: the paper's)",
    )
    p.add_argument(
        "--steady-from", type=nonnegative, help="start of the steady window [s] (default: half the run)"
    )
    _add_seed_arguments(p, "mean +- 95 %% CI over this many packing samples per preset, on Dask")
    p.add_argument(
        "--grains",
        type=count(2, 10_000_000),
        help="the same column of the same sand in this many grains (k x r / r_ref; default: the "
        "paper's 4000, quick 400): do the trends keep their sign at a finer level?",
    )
    p.add_argument(
        "--first-seed",
        type=count(1, 1_000_000),
        default=1,
        help="with --seeds: the packing seeds FIRST .. FIRST + seeds - 1 (default 1), to grow a table "
        "by the seeds it lacks (then --merge)",
    )
    p.add_argument(
        "--merge",
        nargs="+",
        metavar="DIR",
        help="join the seeded tables in these folders (the same runs over other seeds) into one "
        "table in --out; runs nothing",
    )
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser(
        "fmu-env", help="the environment a non-Python FMI host needs for FMUs built without the shim"
    )
    p.add_argument("--shell", action="store_true", help="print export lines")
    p.set_defaults(func=cmd_fmu_env)

    p = sub.add_parser("export-ssp", help="write a scene as an SSP 1.0 package for other SSP engines")
    p.add_argument("scene")
    p.add_argument("-o", "--output", default="scene.ssp")
    p.set_defaults(func=cmd_export_ssp)

    p = sub.add_parser("accuracy", help="error against cost over a ladder of each accuracy knob")
    p.add_argument("scene", nargs="?")
    p.add_argument(
        "--target", type=fraction, default=0.01, help="error target for the recommendation (e.g. 1%%)"
    )
    p.add_argument("--duration", type=positive, help="simulated time [s] instead of the scene's")
    p.add_argument("--out", default=str(RUNS))
    _add_seed_arguments(p, "the ladders on this many packing samples, errors against their spread")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_accuracy)

    p = sub.add_parser("bench", help="DEM throughput, FMU overhead and LAMMPS side by side")
    p.add_argument("--out", default=str(RUNS / "bench"))
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("scenes", help="list the shipped scenes")
    p.set_defaults(func=cmd_scenes)

    p = sub.add_parser("info", help="list an FMU's variables with units")
    p.add_argument("fmu")
    p.set_defaults(func=cmd_info)
    return parser


def main(argv=None) -> int:
    """Run one command; every failure a user can cause ends as one line on stderr and an exit
    code (2: a refused input, 1: a run or set-up that failed, 130: interrupted), not a traceback."""
    from master.cosim.interrupt import Interrupt, raise_keyboard_interrupt

    format_warnings_for_the_command_line()
    args = build_parser().parse_args(argv)
    Interrupt.signum = None
    previous = signal.signal(signal.SIGTERM, raise_keyboard_interrupt)  # SIGTERM stops like Ctrl-C
    try:
        return _dispatch(args)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _dispatch(args) -> int:
    from master.cosim.interrupt import Interrupt

    try:
        return args.func(args)
    except (ConfigError, ValueError) as err:  # scenes, parameters, files, flags: name, value, range
        print(f"sandframe: {err}", file=sys.stderr)
        return 2
    except SandframeError as err:  # a simulation or a set-up that could not go on
        print(f"sandframe: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"sandframe: {Interrupt.why()}", file=sys.stderr)
        return Interrupt.exit_code()
    except OSError as err:  # a full disk, a read-only folder: say which file and why
        where = f"{err.filename}: " if err.filename else ""
        print(f"sandframe: {where}{err.strerror or err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
