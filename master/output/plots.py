"""PNG plots of a run (matplotlib, headless)."""

import math
from pathlib import Path

import numpy as np

from master.analysis.signals import fourier_ratio, peak, top_node
from master.analysis.site import COHERENCE_MIN
from master.analysis.stats import t_half_width
from sandframe_common.atomic import atomic_write


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: Path, dpi: int) -> Path:
    """A figure as PNG, written atomically: a full disk names ``path`` and leaves no half file."""
    path = Path(path)
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
    return path


def plot_run(result, out_dir: Path, summary: dict | None = None) -> list[Path]:
    """The run's PNGs; ``summary`` (recorder.summary) brings the site response and the steady
    depth profile it computed, so they are drawn, not computed again."""
    plt = _plt()
    t, sig = result.time_s, result.signals
    files = []
    deposit = result.info.get("deposit")
    if deposit and deposit.get("stress_profile"):
        files.append(
            plot_deposit(deposit, out_dir / "deposit.png", f"{result.plan.name}: the settled deposit")
        )
    if "bedrock_acceleration" in sig and "surface_acceleration" in sig:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(t, sig["surface_acceleration"], lw=0.8, label="surface (accelerogram 2)")
        ax.plot(t, sig["bedrock_acceleration"], lw=0.8, label="bedrock (accelerogram 1)")
        ax.set(xlabel="time [s]", ylabel="vertical acceleration [m/s2]", title=result.plan.name)
        ax.legend()
        fig.tight_layout()
        files.append(out_dir / "accelerations.png")
        save(fig, files[-1], 120)
        plt.close(fig)
        h = np.mean(np.diff(t))
        # a base at rest has no amplification (no plot: a log axis with nothing on it cannot be
        # drawn); a bin where the base holds nothing has no ratio (not drawn)
        moving = bool(np.any(sig["bedrock_acceleration"] != 0))
        f, ratio = (
            fourier_ratio(t, sig["surface_acceleration"], sig["bedrock_acceleration"]) if moving else ([], [])
        )
        keep = (f > 0) & (f < 0.5 / h) & np.isfinite(ratio) & (ratio > 0) if moving else np.zeros(0, bool)
        if keep.any():
            fig, ax = plt.subplots(figsize=(8, 3.5))
            ax.semilogy(f[keep], ratio[keep], lw=0.8)
            ax.set(
                xlabel="frequency [Hz]",
                ylabel="|A_surface / A_bedrock|",
                title="Fourier amplification",
                xlim=(0, min(200.0, 0.5 / h)),
            )
            fig.tight_layout()
            files.append(out_dir / "amplification.png")
            save(fig, files[-1], 120)
            plt.close(fig)
        site = (summary or {}).get("site_response")
        if site is not None:
            steady = ((summary or {}).get("steady") or {}).get("depth_profile")
            files += plot_site(site, out_dir, result.plan.name, steady_profile=steady)
    horizontal = (summary or {}).get("horizontal")
    if "base_acceleration_x" in sig and "surface_acceleration_x" in sig:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(t, sig["surface_acceleration_x"], lw=0.8, label="surface")
        ax.plot(t, sig["base_acceleration_x"], lw=0.8, label="base (bedrock)")
        ax.set(xlabel="time [s]", ylabel="horizontal acceleration [m/s2]", title=result.plan.name)
        ax.legend()
        fig.tight_layout()
        files.append(out_dir / "accelerations_x.png")
        save(fig, files[-1], 120)
        plt.close(fig)
        if horizontal and horizontal.get("site_response"):
            files += plot_site(horizontal["site_response"], out_dir, f"{result.plan.name}: horizontal (SH)",
                               filename="site_response_x.png")  # fmt: skip
    swept = sorted({s.split("/")[0] for s in sig if "/" in s})
    if swept:
        files += _plot_sweep(result, swept, out_dir, plt)
    nodes = sorted({s.split(".")[0] for s in sig if s.startswith("node")})
    for sfx, name, what in (("", "structure.png", "structure response"),
                            ("_x", "structure_x.png", "sway")):  # fmt: skip
        moved = [np.any(sig[f"{n}.displacement{sfx}"]) for n in nodes if f"{n}.displacement{sfx}" in sig]
        if not any(moved):  # not recorded, or a direction the base did not move (a flat line at zero)
            continue
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for q, ax, unit in zip(
            ("displacement", "velocity", "acceleration"), axes, ("m", "m/s", "m/s2"), strict=True
        ):
            for n in nodes:
                key = f"{n}.{q}{sfx}"
                if key in sig:
                    ax.plot(t, sig[key], lw=0.8, label=n)
            ax.set_ylabel(f"{q}{' (horizontal)' if sfx else ''} [{unit}]")
        axes[0].legend(ncol=4, fontsize=8)
        axes[0].set_title(f"{result.plan.name}: {what} (relative disp./vel., absolute acc.)")
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        files.append(out_dir / name)
        save(fig, files[-1], 120)
        plt.close(fig)
    return files


def plot_deposit(state: dict, path: Path, title: str) -> Path:
    """The settled deposit against height: packing fraction per slab (bulk window shaded), and
    the vertical and horizontal stress against the overburden (soil_fmu.measure's record)."""
    plt = _plt()
    prof = state["stress_profile"]
    y = 0.5 * (np.array(prof["slab_bottom_m"]) + np.array(prof["slab_top_m"]))

    def col(key):
        return np.array([np.nan if v is None else v for v in prof[key]], dtype=float)

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 4.5), sharey=True)
    a1.plot(col("packing_fraction"), y, "o-", ms=3, lw=0.8)
    lo, hi = state["window_m"]
    for ax in (a1, a2):
        ax.axhspan(lo, hi, color="0.92", zorder=0)
    phi = state.get("packing_fraction")
    if phi is not None:
        a1.axvline(phi, color="k", lw=0.6, ls="--", label=f"bulk {phi:.3f}")
        a1.legend(loc="lower left")
    a1.set(xlabel="packing fraction (2D) [-]", ylabel="height above the base [m]",
           title="density (grey: bulk window)")  # fmt: skip
    a2.plot(col("sigma_v_kpa"), y, "o-", ms=3, lw=0.8, label="sigma_v (contacts)")
    a2.plot(col("overburden_kpa"), y, "k--", lw=0.8, label="overburden (weight above)")
    a2.plot(
        col("sigma_h_kpa"),
        y,
        "s-",
        ms=3,
        lw=0.8,
        label=f"sigma_h (K0 = {state.get('k0') or float('nan'):.2f})",
    )
    a2.set(
        xlabel=f"stress [kPa] (column {prof['thickness_m']:.3g} m thick)", title="stress against overburden"
    )
    a2.legend(loc="upper right")
    fig.suptitle(title)
    fig.tight_layout()
    save(fig, path, 110)
    plt.close(fig)
    return path


def plot_column_identification(result: dict, path: Path, wave: str = "p") -> Path:
    """deposit.png of `sandframe deposit`: the DEM's |H1| (grey where the coherence does not
    pass the threshold) with the fitted uniform and the layered continuum columns and the
    resonances found; the coherence below; the pulse's arrival times against height. ``wave``
    's' labels the velocities v_s (a horizontal test: the record still has P-wave keys)."""
    from master.analysis.column import continuum_transfer

    plt = _plt()
    tf = result["transfer_function"]
    f = np.asarray(tf["frequency_hz"], dtype=float)
    amp = np.array([np.nan if v is None else v for v in tf["amplitude"]], dtype=float)
    coh = np.array([np.nan if v is None else v for v in tf["coherence"]], dtype=float)
    ident = result["identification"]
    fig = plt.figure(figsize=(12, 5))
    grid = fig.add_gridspec(3, 2, width_ratios=(2.2, 1))
    ax, axc, axp = fig.add_subplot(grid[:2, 0]), fig.add_subplot(grid[2, 0]), fig.add_subplot(grid[:, 1])
    ok = coh > COHERENCE_MIN
    ax.semilogy(
        f[1:], amp[1:], color="0.75", lw=0.8, label=f"DEM |H1|, coherence <= {COHERENCE_MIN} (not a result)"
    )
    ax.semilogy(f[1:], np.where(ok, amp, np.nan)[1:], lw=1.0, label="DEM |H1|")
    fit = ident.get("continuum_fit") or {}
    if fit.get("v_p_m_s"):
        model = np.abs(
            continuum_transfer(f[1:], [(ident["height_m"], fit["v_p_m_s"], fit["damping_ratio"], 1.0)])
        )
        ax.semilogy(f[1:], model, "k--", lw=0.9,
                    label=f"uniform continuum: v_{wave} {fit['v_p_m_s']:.0f} m/s, "
                    f"zeta {fit['damping_ratio']:.3f} ({fit['rms_log10_ratio']:.2f} dec. RMS)")  # fmt: skip
    lay = result.get("layered_continuum")
    if lay:
        layers = [(x["thickness_m"], x["v_p_m_s"], x["damping_ratio"], 1.0) for x in lay["layers_top_down"]]
        ax.semilogy(f[1:], np.abs(continuum_transfer(f[1:], layers)), ":", color="tab:red", lw=1.0,
                    label=f"layered continuum (pulse) ({lay['rms_log10_ratio']:.2f} dec. RMS)")  # fmt: skip
    for k, r in enumerate(ident.get("resonances", []), start=1):
        ax.annotate(f"f{k} {r['frequency_hz']:.1f} Hz", (r["frequency_hz"], r["amplitude"]),
                    textcoords="offset points", xytext=(4, 6), fontsize=8)  # fmt: skip
    band = result["white_noise"]["band_hz"]
    waves = result.get("waves", "vertical (P waves)")
    ax.set(ylabel="|surface / base|", title=f"{result['scene']}: white-noise test, {waves}",
           xlim=(0, min(f[-1], 1.2 * band[1])))  # fmt: skip
    ax.legend(fontsize=7, loc="upper right")
    axc.plot(f, coh, lw=0.8, color="tab:orange")
    axc.axhline(COHERENCE_MIN, color="0.5", lw=0.6, ls="--")
    axc.set(xlabel="frequency [Hz]", ylabel="coherence", ylim=(0, 1.05), xlim=ax.get_xlim())
    pulse = result.get("pulse")
    if pulse:
        h = [p["height_m"] for p in pulse["points"]]
        t = [1e3 * p["arrival_s"] for p in pulse["points"]]
        axp.plot(t, h, "o", label="delay behind the base (cross-correlation)")
        tt = np.linspace(min(t), max(t), 10)
        axp.plot(tt, pulse["intercept_m"] + pulse["v_p_m_s"] * tt / 1e3, "k--", lw=0.8,
                 label=f"slope v_{wave} = {pulse['v_p_m_s']:.0f} m/s")  # fmt: skip
        axp.set(xlabel="travel time [ms]", ylabel="height above the base [m]", title="pulse travel time")
        axp.legend(fontsize=8)
    else:
        axp.axis("off")
    fig.tight_layout()
    save(fig, path, 110)
    plt.close(fig)
    return path


def plot_site(site: dict, out_dir: Path, title: str, steady_profile: dict | None = None,
              filename: str = "site_response.png") -> list[Path]:  # fmt: skip
    """``filename`` (site_response.png) from a site response (recorder.site_summary): |H1| with
    the coherence below it, 5 %-damped PSA of bedrock and surface, their ratio; depth_profile.png
    where the run measured probes (with the steady window's profile where given). Values read
    back from summary.json may be null where they were not finite: drawn as gaps."""
    plt = _plt()

    def arr(x):
        return np.asarray(x, dtype=float)  # null -> nan

    tf, rs = site["transfer_function"], site["response_spectrum"]
    fig = plt.figure(figsize=(13, 4.4))
    grid = fig.add_gridspec(2, 3, height_ratios=(3, 1), hspace=0.08)
    f = arr(tf["frequency_hz"])
    ax = fig.add_subplot(grid[0, 0])
    # |H1| is a result only where the coherence says the surface follows the bedrock: drawn
    # there; grey elsewhere (a 20 Hz sine's |H1| of 1e3 between 40 and 500 Hz at coherence 0.1
    # was drawn as if it were one).
    amp, coh = arr(tf["amplitude"])[1:], arr(tf["coherence"])[1:]
    ax.semilogy(f[1:], amp, color="0.8", lw=0.8, label=f"coherence <= {COHERENCE_MIN} (not a result)")
    ax.semilogy(
        f[1:], np.where(coh > COHERENCE_MIN, amp, np.nan), "C0", lw=1.2, label=f"coherence > {COHERENCE_MIN}"
    )
    ax.legend(fontsize=7, loc="upper right")
    ax.set(ylabel="|H1| surface / bedrock", title="transfer function (Welch H1)")
    ax.tick_params(labelbottom=False)
    ax2 = fig.add_subplot(grid[1, 0], sharex=ax)
    ax2.plot(f[1:], arr(tf["coherence"])[1:], "C1", lw=0.8)
    ax2.axhline(COHERENCE_MIN, color="0.6", lw=0.6, ls="--")
    ax2.set(xlabel="frequency [Hz]", ylabel="coherence", ylim=(0, 1.05))
    T = arr(rs["period_s"])
    ax = fig.add_subplot(grid[:, 1])
    ax.loglog(T, arr(rs["psa_bedrock_m_s2"]), label="bedrock")
    ax.loglog(T, arr(rs["psa_surface_m_s2"]), label="surface")
    ax.set(xlabel="period [s]", ylabel="PSA [m/s2]", title=f"{rs['damping']:.0%}-damped response spectra")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[:, 2])
    ax.semilogx(T, arr(rs["psa_ratio_surface_over_bedrock"]))
    ax.axhline(1.0, color="0.6", lw=0.6)
    ax.set(xlabel="period [s]", ylabel="PSA surface / bedrock", title="spectral ratio")
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.12, top=0.86, wspace=0.3)
    path = Path(out_dir) / filename
    save(fig, path, 110)
    plt.close(fig)
    files = [path]
    whole = site.get("depth_profile")
    if whole is not None:
        horizontal = whole.get("strain_convention", "").startswith("shear")
        files.append(plot_depth_profile(whole, steady_profile, Path(out_dir), title, horizontal))
    return files


def plot_depth_profile(whole: dict, steady: dict | None, out_dir: Path, title: str,
                       horizontal: bool = False) -> Path:  # fmt: skip
    """depth_profile.png: peak and RMS acceleration at the bedrock, the layer-interface probes
    and the surface band against depth; each layer's peak vertical strain over its thickness
    (``horizontal``: depth_profile_x.png, the horizontal accelerations and the shear strains)."""
    axis_word, strain_word = ("horizontal", "shear") if horizontal else ("vertical", "vertical")
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.6), sharey=True)
    for prof, style, label in ((whole, "-", "whole run"), (steady, "--", "steady window")):
        if prof is None:
            continue
        pts = [p for p in prof["points"] if p["peak_acceleration_m_s2"] is not None]
        d = [p["depth_m"] for p in pts]
        ax.plot(
            [p["peak_acceleration_m_s2"] for p in pts], d, "o" + style, color="C0", label=f"peak, {label}"
        )
        ax.plot([p["rms_acceleration_m_s2"] for p in pts], d, "s" + style, color="C1", label=f"RMS, {label}")
        top = prof["points"][-1]["depth_m"] + prof["points"][-1]["height_m"]
        for layer in prof["layers"]:
            if "peak_strain" in layer:
                span = [top - layer["bottom_m"], top - layer["top_m"]]
                bx.plot([layer["peak_strain"]] * 2, span, style, color="C2", lw=2,
                        label=f"peak |strain|, {label}" if layer["layer"] == 1 else None)  # fmt: skip
    for p in whole["points"]:
        ax.annotate(p["point"], (0, p["depth_m"]), xycoords=("axes fraction", "data"), fontsize=7,
                    xytext=(3, 3), textcoords="offset points", color="0.4")  # fmt: skip
    ax.set(xlabel=f"{axis_word} acceleration [m/s2]", ylabel="depth below the settled surface [m]",
           title="acceleration with depth")  # fmt: skip
    ax.invert_yaxis()
    ax.legend(fontsize=7)
    bx.set(xlabel=f"{strain_word} strain [-] (per layer)", title="peak strain of each layer")
    bx.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    if bx.get_legend_handles_labels()[0]:
        bx.legend(fontsize=7)
    else:  # a layer's strain needs its two bounding points' displacements in the recording
        bx.text(0.5, 0.5, "no layer strain: the probes' and surface's\ndisplacements were not recorded",
                ha="center", va="center", transform=bx.transAxes, fontsize=8, color="0.4")  # fmt: skip
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(out_dir) / ("depth_profile_x.png" if horizontal else "depth_profile.png")
    save(fig, path, 110)
    plt.close(fig)
    return path


def _plot_sweep(result, labels, out_dir, plt) -> list[Path]:
    """Top-node displacement of each swept structure, and its peak against the swept value: axially
    and in sway, each direction that moved (a still direction would draw a flat line at zero)."""
    files = []
    for suffix, word, tail in ((".displacement", "top displacement (relative)", ""),
                               (".displacement_x", "top sway (relative)", "_x")):  # fmt: skip
        files += _plot_sweep_direction(result, labels, out_dir, plt, suffix, word, tail)
    return files


def _plot_sweep_direction(result, labels, out_dir, plt, suffix, word, tail) -> list[Path]:
    t, sig = result.time_s, result.signals
    series = []
    for label in labels:
        key = f"{label}/{top_node(s for s in sig if s.startswith(label + '/'))}{suffix}"
        if key in sig:
            series.append((label, sig[key]))
    if not any(np.any(y) for _, y in series):
        return []
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for label, y in series:
        ax.plot(t, y, lw=0.7, label=label)
    ax.set(xlabel="time [s]", ylabel=f"{word} [m]", title=f"{result.plan.name}: sweep")
    ax.legend(fontsize=7)
    fig.tight_layout()
    files = [out_dir / f"sweep_top_displacement{tail}.png"]
    save(fig, files[-1], 120)
    plt.close(fig)
    try:
        key = labels[0].split("=")[0]
        values = [float(lbl.split("=")[1]) for lbl, _ in series]
    except (IndexError, ValueError):
        return files
    order = np.argsort(values)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(np.array(values)[order], np.array([peak(y) for _, y in series])[order], "o-")
    ax.set(xlabel=key, ylabel=f"peak {word.replace(' (relative)', '')} [m]",
           title="peak against the swept parameter")  # fmt: skip
    fig.tight_layout()
    files.append(out_dir / f"peak_vs_sweep{tail}.png")
    save(fig, files[-1], 120)
    plt.close(fig)
    return files


def _axis_positions(values):
    """Numbers stay numbers; anything else (a preset, a list of ratios) becomes a category."""
    try:
        return [float(v) for v in values], None
    except (TypeError, ValueError):
        return list(range(len(values))), [str(v) for v in values]


def plot_study(study, out_dir: Path, points: list[dict], metrics: list[str], ensembles: list) -> list[Path]:
    """Each metric against each axis (mean and 95 % CI band, a line per value of the other
    axes), and the ensembles of surface accelerograms (members, mean, band): ``ensembles`` is
    a list of (title, [(time [s], surface acceleration [m/s2]), ...]), at most 6 drawn."""
    plt = _plt()
    files = []
    for axis in study.axes:
        others = [a for a in study.axes if a != axis]
        groups: dict = {}
        for p in points:
            groups.setdefault(tuple(str(p["point"][a]) for a in others), []).append(p)
        n = len(metrics)
        cols = min(3, n) or 1
        rows = math.ceil(n / cols) or 1
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
        for ax, metric in zip(axes.flat, metrics, strict=False):
            for other, pts in groups.items():
                xs, cats = _axis_positions([p["point"][axis] for p in pts])
                st = [p["metrics"].get(metric, {}) for p in pts]
                mean = np.array([np.nan if s.get("mean") is None else s["mean"] for s in st])
                lo = np.array([np.nan if s.get("ci_low") is None else s["ci_low"] for s in st])
                hi = np.array([np.nan if s.get("ci_high") is None else s["ci_high"] for s in st])
                label = ", ".join(f"{a}={v}" for a, v in zip(others, other, strict=True)) or None
                line = ax.plot(xs, mean, "o-", lw=1, label=label)[0]
                ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
                if cats:
                    ax.set_xticks(xs, cats, rotation=20)
            ax.set(xlabel=axis, title=metric)
            ax.title.set_fontsize(9)
        for ax in list(axes.flat)[n:]:
            ax.axis("off")
        if len(groups) > 1:
            axes.flat[0].legend(fontsize=7)
        fig.suptitle(f"{study.name}: mean and 95 % CI over {len(study.seeds)} seeds", fontsize=10)
        fig.tight_layout()
        path = out_dir / f"stats-vs-{axis.replace('.', '_')}.png"
        save(fig, path, 110)
        plt.close(fig)
        files.append(path)
    shown = ensembles[:6]
    if shown:
        fig, axes = plt.subplots(len(shown), 1, figsize=(8, 2.4 * len(shown)), squeeze=False, sharex=True)
        drawn = False
        for ax, (label, series) in zip(axes[:, 0], shown, strict=True):
            if not series:
                continue
            drawn = True
            n = min(len(t) for t, _ in series)
            t = series[0][0][:n]
            a = np.array([v[:n] for _, v in series])
            for v in a:
                ax.plot(t, v, color="0.7", lw=0.5)
            mean = a.mean(axis=0)
            ax.plot(t, mean, "k", lw=1, label=f"mean of {len(a)}")
            if len(a) > 1:
                half = t_half_width(a.std(axis=0, ddof=1), len(a))
                ax.fill_between(
                    t, mean - half, mean + half, color="C0", alpha=0.3, lw=0, label="95 % CI of the mean"
                )
            ax.set(ylabel="surface acc. [m/s2]", title=label)
            ax.title.set_fontsize(9)
            ax.legend(fontsize=7, loc="upper right")
        axes[-1, 0].set_xlabel("time [s]")
        fig.tight_layout()
        if drawn:
            path = out_dir / "surface-ensemble.png"
            save(fig, path, 110)
            files.append(path)
        plt.close(fig)
    return files


def plot_identification_sway(result: dict, path: Path) -> Path:
    """identify.png in sway: each storey's stiffness ratio k/k0 and crack depth at the given
    position, with their 95 % bootstrap intervals (and the known a/h where given)."""
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.8))
    rows = result["storeys"]
    storeys = np.arange(1, len(rows) + 1)
    ratio = np.array([r["stiffness_ratio"] for r in rows])
    ax.bar(storeys, ratio, color="C0", alpha=0.7, label="identified k/k0")
    ci = [r.get("stiffness_ratio_ci") for r in rows]
    if all(c is not None for c in ci):
        lo, hi = np.array([c[0] for c in ci]), np.array([c[1] for c in ci])
        ax.errorbar(storeys, ratio, yerr=[ratio - lo, hi - ratio], fmt="none", ecolor="k", capsize=4,
                    label="95 % bootstrap")  # fmt: skip
    ax.set(xlabel="storey", ylabel="sway stiffness ratio k / k0", ylim=(0, 1.1), xticks=storeys,
           title="storey sway stiffness")  # fmt: skip
    ax.legend(fontsize=7, loc="lower right")
    depth = np.array([np.nan if r["crack_depth_ratio"] is None else r["crack_depth_ratio"] for r in rows])
    bx.bar(storeys, np.nan_to_num(depth), color="C1", alpha=0.7,
           label=f"a/d at xi = {result['crack_position']:g}")  # fmt: skip
    for j, r in zip(storeys, rows, strict=True):
        c = r.get("crack_depth_ci")
        if c is not None:
            top = 0.62 if c[1] is None else c[1]
            bx.plot([j, j], [c[0] if c[0] is not None else 0.62, top], color="k", lw=1.5)
    ref = result.get("reference")
    if ref is not None:
        bx.plot(storeys, ref["crack_depth_ratios"], "D", color="C2", label=ref["label"])
    bx.axhline(0.6, color="0.5", ls=":", lw=1, label="a/d 0.6: the bending compliance's limit")
    bx.set(xlabel="storey", ylabel="crack depth ratio a/d", ylim=(0, 0.7), xticks=storeys,
           title="crack depth at the given position")  # fmt: skip
    bx.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    path = Path(path)
    save(fig, path, 110)
    plt.close(fig)
    return path


def plot_identification(result: dict, path: Path) -> Path:
    """identify.png: identified a/h per storey with its uncertainty (and the known a/h where
    given); measured against the identified model's frequencies."""
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.8))
    x = np.asarray(result["crack_depth_ratios"], dtype=float)
    std = np.array([np.nan if v is None else v for v in result["std"]], dtype=float)
    storeys = np.arange(1, x.size + 1)
    unresolved = set(result["unresolved_storeys"])
    colors = ["C3" if j in unresolved else "C0" for j in storeys]
    ax.bar(storeys, x, color=colors, alpha=0.7, label="identified (red: not resolved)")
    finite = np.isfinite(std)
    ax.errorbar(storeys[finite], x[finite], yerr=2 * std[finite], fmt="none", ecolor="k", capsize=4,
                label="+- 2 std")  # fmt: skip
    ref = result.get("reference")
    if ref is not None:
        ax.plot(storeys, ref["crack_depth_ratios"], "D", color="C2", label=ref["label"])
    ax.set(xlabel="storey", ylabel="crack depth ratio a/h", ylim=(0, 1), xticks=storeys,
           title="identified crack depth ratios")  # fmt: skip
    ax.legend(fontsize=7, loc="upper right")
    for j in storeys[~finite]:
        ax.annotate("unbounded", (j, x[j - 1]), ha="center", va="bottom", fontsize=7, xytext=(0, 2),
                    textcoords="offset points")  # fmt: skip
    fm, fmod = np.asarray(result["frequencies_measured_hz"]), np.asarray(result["frequencies_model_hz"])
    modes = np.arange(1, fm.size + 1)
    noise = 100 * result["noise_rel"]
    bx.axhspan(-noise, noise, color="0.85", label=f"+- the frequency uncertainty ({noise:.2g} %)")
    bx.plot(modes, 100 * (fmod - fm) / fm, "o", color="C0", label="identified model - measured")
    for k, f in zip(modes, fm, strict=True):
        bx.annotate(
            f"{f:.2f} Hz", (k, 0), ha="center", fontsize=7, xytext=(0, -14), textcoords="offset points"
        )
    lim = max(2 * noise, 1.2 * float(np.max(np.abs(100 * (fmod - fm) / fm))))
    bx.set(xlabel="mode", ylabel="frequency residual [%]", xticks=modes, ylim=(-lim, lim),
           title="frequencies: model against measured")  # fmt: skip
    bx.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    save(fig, path, 110)
    plt.close(fig)
    return path


def plot_accuracy_pareto(result: dict, path: Path) -> Path:
    """Error against cost: each accuracy knob's largest relative error against its wall time."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    knobs = dict.fromkeys(r["knob"] for r in result["table"])
    for knob in knobs:
        # The reference run of each ladder has error 0 by construction: it is not a point.
        rows = [
            r for r in result["table"] if r["knob"] == knob and r.get("err") and max(r["err"].values()) > 0
        ]
        x = [r["wall_s"] for r in rows]
        y = [max(r["err"].values()) for r in rows]
        ax.loglog(x, y, "o-", label=knob)
    ax.set(
        xlabel="wall time per run [s]",
        ylabel="largest relative error [-]",
        title=f"{result['scene']}: error against cost",
    )
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    save(fig, path, 120)
    plt.close(fig)
    return path


def plot_reproduce(runs: dict, column_ratios, presets, top: str, col_peaks, out_dir: Path) -> None:
    """The paper reproduction's figures: column peak against a/h, accelerograms, frame per preset."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(column_ratios, np.array(col_peaks) * 1e6, "o-")
    ax.set(
        xlabel="crack depth ratio a/h",
        ylabel="peak tip displacement [um]",
        title="Column on dense sand (Fig. 5)",
    )
    fig.tight_layout()
    save(fig, out_dir / "peak_vs_ah.png", 120)
    plt.close(fig)
    d = runs["dense"]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(d.time_s, d.signals["surface_acceleration"], lw=0.6, label="surface (accelerogram 2)")
    ax.plot(d.time_s, d.signals["bedrock_acceleration"], lw=0.8, label="bedrock (accelerogram 1)")
    ax.set(xlabel="time [s]", ylabel="acceleration [m/s2]", title="Dense deposit (Fig. 4)")
    ax.legend()
    fig.tight_layout()
    save(fig, out_dir / "accelerograms.png", 120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for p in presets:
        ax.plot(runs[p].time_s, runs[p].signals[f"frame_damaged/{top}.displacement"] * 1e3, lw=0.7, label=p)
    b = runs["bedrock"]
    ax.plot(b.time_s, b.signals[f"frame_damaged/{top}.displacement"] * 1e3, "k", lw=0.7, label="bedrock only")
    ax.set(xlabel="time [s]", ylabel="top floor displacement [mm]", title="Damaged frame (Figs 7, 10, 11)")
    ax.legend(ncol=4, fontsize=8)
    fig.tight_layout()
    save(fig, out_dir / "frame_presets.png", 120)
    plt.close(fig)


def plot_pystrata(cross: dict, dem_tf: dict, path: Path, title: str) -> Path:
    """deposit_pystrata.png: the DEM's |H1| (coherent bins) with pystrata's prediction through the
    same estimator, its band over the damping's 95 % interval, and each model's resonances."""
    plt = _plt()
    f = np.asarray(dem_tf["frequency_hz"], dtype=float)
    amp = np.array([np.nan if v is None else v for v in dem_tf["amplitude"]], dtype=float)
    coh = np.array([np.nan if v is None else v for v in dem_tf["coherence"]], dtype=float)
    h = cross["h1"]
    fm = np.asarray(h["frequency_hz"])
    fig, ax = plt.subplots(figsize=(9, 4.2))
    ax.semilogy(f[1:], amp[1:], color="0.75", lw=0.8, label=f"DEM |H1|, coherence <= {COHERENCE_MIN}")
    ax.semilogy(
        f[1:], np.where(coh > COHERENCE_MIN, amp, np.nan)[1:], "C0", lw=1.2, label="DEM |H1| (coherent)"
    )
    ax.semilogy(
        fm[1:], np.asarray(h["pystrata"])[1:], "k--", lw=1.0, label="pystrata, the DEM's profile and damping"
    )
    low, high = np.asarray(h["pystrata_high_damping"])[1:], np.asarray(h["pystrata_low_damping"])[1:]
    ax.fill_between(
        fm[1:], low, high, color="0.7", alpha=0.5, label="pystrata over the damping's 95 % interval"
    )
    for x in cross["frequencies"]:
        ax.axvline(x["pystrata_hz"], color="0.4", lw=0.6, ls=":")
    zeta = cross["damping_ratio"]
    strain = (cross.get("shear_strain") or {}).get("peak")
    note = f"zeta {zeta:.4f}" + (f", peak shear strain {strain:.2g}" if strain else "")
    ax.set(xlabel="frequency [Hz]", ylabel="|surface / base| (Welch H1)", title=f"{title} ({note})")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, path, 120)
    plt.close(fig)
    return path


def plot_modulus_curves(result: dict, path: Path) -> Path:
    """modulus.png: G/G_max and the damping ratio against shear strain, each interval of the DEM
    column (mean over seeds, the 95 % interval of the mean as bars) with Darendeli's curve at its
    mean effective stress, and the Seed-Idriss sand range."""
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.6))
    ref = result.get("reference") or {}
    strains = np.asarray(ref.get("strains", []), dtype=float)
    si = ref.get("seed_idriss_sand") or {}
    if si:
        ax.fill_between(strains, si["mod_reduc_mean"], si["mod_reduc_upper"], color="0.85",
                        label="Seed & Idriss sand, mean to upper")  # fmt: skip
        bx.fill_between(strains, si["damping_lower"], si["damping_mean"], color="0.85",
                        label="Seed & Idriss sand, lower to mean")  # fmt: skip
    for k, iv in enumerate(result["intervals"]):
        rows = [r for r in iv["rows"] if r["n"]]
        x = np.array([r["strain"]["mean"] for r in rows])
        color = f"C{k}"
        stress = rows[0]["stress_pa"]["mean"] / 1e3 if rows else float("nan")
        for axis, q in ((ax, "g_over_gmax"), (bx, "damping")):
            y = np.array([r[q]["mean"] for r in rows], dtype=float)
            err = np.array([r[q]["half_width"] or 0.0 for r in rows], dtype=float)
            axis.errorbar(x, y, yerr=err, fmt="o-", color=color, ms=4, lw=1.0, capsize=2,
                          label=f"DEM interval {iv['interval']} ({stress:.1f} kPa)")  # fmt: skip
        if k < len(ref.get("darendeli", [])):
            d = ref["darendeli"][k]
            ax.semilogx(strains, d["g_over_gmax"], "--", color=color, lw=0.8)
            label = "Darendeli at each interval's stress" if k == 0 else None
            bx.semilogx(strains, d["damping"], "--", color=color, lw=0.8, label=label)
    ax.set(xscale="log", xlabel="shear strain amplitude [-]", ylabel="G / G_max", ylim=(0, 1.1),
           title="modulus reduction")  # fmt: skip
    bx.set(xscale="log", xlabel="shear strain amplitude [-]", ylabel="damping ratio [-]", title="damping")
    ax.legend(fontsize=7)
    bx.legend(fontsize=7)
    n = len(result.get("seeds", []))
    fig.suptitle(f"the DEM sand against sand curves ({n} seeds; dashed: Darendeli at each interval's stress)",
                 fontsize=10)  # fmt: skip
    fig.tight_layout()
    save(fig, path, 120)
    plt.close(fig)
    return path
