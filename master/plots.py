"""PNG plots of a run (matplotlib, headless)."""

from pathlib import Path

import numpy as np

from .signals import fourier_ratio


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_run(result, out_dir: Path) -> list[Path]:
    plt = _plt()
    t, sig = result.time_s, result.signals
    files = []
    if "bedrock_acceleration" in sig and "surface_acceleration" in sig:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(t, sig["surface_acceleration"], lw=0.8, label="surface (accelerogram 2)")
        ax.plot(t, sig["bedrock_acceleration"], lw=0.8, label="bedrock (accelerogram 1)")
        ax.set(xlabel="time [s]", ylabel="vertical acceleration [m/s2]", title=result.plan.name)
        ax.legend()
        fig.tight_layout()
        files.append(out_dir / "accelerations.png")
        fig.savefig(files[-1], dpi=120)
        plt.close(fig)
        h = np.mean(np.diff(t))
        f, ratio = fourier_ratio(t, sig["surface_acceleration"], sig["bedrock_acceleration"])
        fig, ax = plt.subplots(figsize=(8, 3.5))
        keep = (f > 0) & (f < 0.5 / h)
        ax.semilogy(f[keep], ratio[keep], lw=0.8)
        ax.set(
            xlabel="frequency [Hz]",
            ylabel="|A_surface / A_bedrock|",
            title="Fourier amplification",
            xlim=(0, min(200.0, 0.5 / h)),
        )
        fig.tight_layout()
        files.append(out_dir / "amplification.png")
        fig.savefig(files[-1], dpi=120)
        plt.close(fig)
    swept = sorted({s.split("/")[0] for s in sig if "/" in s})
    if swept:
        files += _plot_sweep(result, swept, out_dir, plt)
    nodes = sorted({s.split(".")[0] for s in sig if s.startswith("node")})
    if nodes:
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for q, ax, unit in zip(
            ("displacement", "velocity", "acceleration"), axes, ("m", "m/s", "m/s2"), strict=True
        ):
            for n in nodes:
                key = f"{n}.{q}"
                if key in sig:
                    ax.plot(t, sig[key], lw=0.8, label=n)
            ax.set_ylabel(f"{q} [{unit}]")
        axes[0].legend(ncol=4, fontsize=8)
        axes[0].set_title(f"{result.plan.name}: structure response (relative disp./vel., absolute acc.)")
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        files.append(out_dir / "structure.png")
        fig.savefig(files[-1], dpi=120)
        plt.close(fig)
    return files


def _plot_sweep(result, labels, out_dir, plt) -> list[Path]:
    """Top-node displacement of each swept structure, and its peak against the swept value."""
    t, sig = result.time_s, result.signals
    files = []
    fig, ax = plt.subplots(figsize=(8, 3.5))
    peaks = []
    for label in labels:
        key = f"{label}/node4.displacement"
        if key in sig:
            ax.plot(t, sig[key], lw=0.7, label=label)
            peaks.append((label, float(np.max(np.abs(sig[key])))))
    ax.set(xlabel="time [s]", ylabel="top displacement (relative) [m]", title=f"{result.plan.name}: sweep")
    ax.legend(fontsize=7)
    fig.tight_layout()
    files.append(out_dir / "sweep_top_displacement.png")
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    try:
        key = labels[0].split("=")[0]
        values = [float(lbl.split("=")[1]) for lbl, _ in peaks]
    except (IndexError, ValueError):
        return files
    order = np.argsort(values)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(np.array(values)[order], np.array([p for _, p in peaks])[order], "o-")
    ax.set(xlabel=key, ylabel="peak top displacement [m]", title="peak against the swept parameter")
    fig.tight_layout()
    files.append(out_dir / "peak_vs_sweep.png")
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    return files
