"""The trend tables as files and Markdown: the single run's and the seeded one's, written
atomically and read back, and seeded tables over disjoint seeds joined into one."""

import json
from pathlib import Path

from master.analysis.stats import mean_ci
from sandframe_common.atomic import atomic_write
from sandframe_common.errors import ConfigError, warn

from .scenario import PAPER, PRESETS


def write_seed_table(out: dict, out_dir: Path) -> None:
    """reproduce-seeds.json and .md in ``out_dir``."""
    out_dir = Path(out_dir)
    text = json.dumps(out, indent=2, default=plain)
    atomic_write(out_dir / "reproduce-seeds.json", lambda tmp: tmp.write_text(text), make_parents=True)
    table = seeds_table(out)
    atomic_write(out_dir / "reproduce-seeds.md", lambda tmp: tmp.write_text(table))


def plain(obj):
    """numpy values as JSON: an array as its list, a scalar as its float."""
    return obj.tolist() if hasattr(obj, "tolist") else float(obj)


def read_seed_table(where: Path) -> dict:
    """A seeded table from its folder (reproduce-seeds.json in it) or from the JSON file."""
    f = Path(where) / "reproduce-seeds.json" if Path(where).is_dir() else Path(where)
    try:
        out = json.loads(f.read_text())
    except (OSError, ValueError) as e:
        raise ConfigError(f"reproduce --merge: cannot read a seeded table from {str(where)!r}: {e}") from None
    if not isinstance(out, dict) or "rows" not in out or "seeds" not in out:
        raise ConfigError(f"reproduce --merge: {str(f)!r} is not a table of reproduce --seeds")
    return out


# what must agree for two seeded tables to be parts of one
MERGE_SAME = ("quick", "duration_s", "deposit", "steady_from_s")


def merge_seed_tables(parts: list[dict]) -> dict:
    """One seeded table from tables over disjoint seeds of the same runs (reproduce_seeds with
    first_seed): every row's per-seed values joined, its mean, CI and verdict recomputed.

    Refused (ConfigError, naming the field) when the parts differ in what was run - duration,
    steady window, deposit (grain count, material) - or share a seed. A table written before
    seed_list was recorded holds the seeds 1 .. seeds."""
    if len(parts) < 2:
        raise ConfigError(f"reproduce --merge: {len(parts)} table(s) given, expected at least 2")
    seed_lists = [list(p.get("seed_list") or range(1, int(p["seeds"]) + 1)) for p in parts]
    for i, p in enumerate(parts[1:], start=1):
        for k in MERGE_SAME:
            if p.get(k) != parts[0].get(k):
                raise ConfigError(
                    f"reproduce --merge: table {i + 1} has {k} = {p.get(k)!r}, table 1 {parts[0].get(k)!r}: "
                    "only parts of the same runs over other seeds can be joined"
                )
        if [r["trend"] for r in p["rows"]] != [r["trend"] for r in parts[0]["rows"]]:
            raise ConfigError(f"reproduce --merge: table {i + 1} has other rows than table 1")
    codes = [p.get("code_version") for p in parts]
    known = {c for c in codes if c}
    if len(known) > 1:
        raise ConfigError(
            f"reproduce --merge: the tables ran other code (code versions {', '.join(map(str, codes))}): "
            "samples of two models are not one sample; rerun the older part"
        )
    for i, c in enumerate(codes):
        if not c:
            warn(f"reproduce --merge: table {i + 1} does not record the code it ran (written before "
                 "tables did): joined on trust that its model is the others'")  # fmt: skip
    machines = [p.get("machine") for p in parts]
    if len({json.dumps(m, sort_keys=True) for m in machines if m}) > 1:
        warn("reproduce --merge: the tables were made on other machines (their 'machine' entries): "
             "valid samples of one model, but the same seed gives another deposit there")  # fmt: skip
    joined = sorted(s for sl in seed_lists for s in sl)
    if len(set(joined)) != len(joined):
        twice = sorted({s for s in joined if joined.count(s) > 1})
        raise ConfigError(f"reproduce --merge: seeds {twice} are in more than one table; each seed once")
    rows = []
    for k, row in enumerate(parts[0]["rows"]):
        values = [v for p in parts for v in p["rows"][k]["values"]]
        s = mean_ci(values)
        ref = row["reference"]
        resolved = s["ci_low"] is not None and (s["ci_low"] > ref or s["ci_high"] < ref)
        rows.append({"trend": row["trend"], "paper": row["paper"], "reference": ref, **s,
                     "resolved": bool(resolved), "values": values})  # fmt: skip
    density = {}
    for preset, d in (parts[0].get("preset_density") or {}).items():
        density[preset] = {}
        for key in d:
            values = [v for p in parts for v in p["preset_density"][preset][key]["values"]]
            density[preset][key] = {**mean_ci(values), "values": values}
    # each seed's values in the order of its parts' seed lists, so seed_list matches them
    return {**parts[0], "seeds": len(joined), "seed_list": [s for sl in seed_lists for s in sl],
            "code_version": next(iter(known), None), "machine": machines,
            "rows": rows, "preset_density": density, "merged_from": seed_lists}  # fmt: skip


def density_line(density: dict) -> str:
    """'dense: phi 0.841 +- 0.002 (e 0.189), ...' for the tables (a single run: no interval)."""

    def show(s):
        if s.get("mean") is None:
            return "n/a"
        return f"{s['mean']:.3f}" + (f" +- {s['half_width']:.3f}" if s.get("half_width") is not None else "")

    return "; ".join(
        f"{p}: packing fraction {show(d['packing_fraction'])}, void ratio {show(d['void_ratio'])}, "
        f"coordination {show(d['coordination_number'])}"
        for p, d in density.items()
    )


def seeds_table(out: dict) -> str:
    """The seeded trend table (mean +- 95 % CI, sign resolved) as Markdown."""
    n = out["seeds"]
    lines = [
        f"| trend | paper | ours: mean +- 95 % CI over {n} seeds | sign resolved |",
        "|---|---|---|---|",
    ]
    for r in out["rows"]:
        if r["mean"] is None:
            ours = "(no sample)"
        elif r["half_width"] is None:
            ours = f"{r['mean']:.4g} (n = {r['n']}, no interval)"
        else:
            ours = f"{r['mean']:.4g} +- {r['half_width']:.2g}"
        side = ">" if r["mean"] is not None and r["mean"] > r["reference"] else "<"
        verdict = (
            f"yes ({side} {r['reference']:g})"
            if r["resolved"]
            else "no (CI contains {:g})".format(r["reference"])
        )
        lines.append(f"| {r['trend']} | {r['paper']} | {ours} | {verdict} |")
    d = out.get("deposit") or {}
    if d.get("stiffness_reference_radius_m"):
        lines.append("")
        lines.append(
            f"Deposit: {d['n_grains']} grains of the paper's sand (k_n, k_s x r / "
            f"{d['stiffness_reference_radius_m'] * 1e3:.3f} mm, the paper's grain count's mean radius)."
        )
    if out.get("preset_density"):
        lines.append("")
        lines.append(f"The presets' measured bulk state (mean +- 95 % CI over {n} seeds): "
                     + density_line(out["preset_density"]) + ".")  # fmt: skip
    made = out.get("machine")
    made = [m for m in (made if isinstance(made, list) else [made]) if isinstance(m, dict)]
    if made:  # tables written before they recorded it say nothing here
        where = sorted({f"{m['cpu']} (numba {m['numba']}, numpy {m['numpy']})" for m in made})
        lines.append("")
        lines.append(f"Made on {'; '.join(where)}; seeds {out.get('seed_list')}, code "
                     f"{out.get('code_version')} (the same seed settles the same deposit on one kind of "
                     "machine).")  # fmt: skip
    bo = out["bedrock_only"]
    lines.append("")
    lines.append(
        "Bedrock-driven (no soil, no packing sample, one run): frame damaged vs intact, peak top disp. "
        f"{bo['frame_damaged_vs_intact_bedrock_pct']:+.2f} % (paper +34.73 %), peak top acc. "
        f"{bo['frame_acc_damaged_vs_intact_bedrock_pct']:+.2f} % (paper +28.25 %)."
    )
    return "\n".join(lines) + "\n"


def _cells(rows) -> list[tuple[str, str, callable]]:
    """(trend, paper, how one set of rows shows it)."""

    def pct_of(key):
        return lambda r: f"{r[key]:+.2f} %"

    return [
        ("motion amplifies bedrock -> surface (peak acc. ratio; dense / medium / loose)", "> 1",
         lambda r: " / ".join(f"{r['amplification_peak_surface_over_bedrock'][p]:.2f}" for p in PRESETS)),
        ("Fourier ratio surface/bedrock at 20 Hz (dense / medium / loose)", "> 1",
         lambda r: " / ".join(f"{r['amplification_fourier_at_20hz'][p]:.2f}" for p in PRESETS)),
        ("column tip displacement grows with a/h (0 .. 0.8, dense)", "yes",
         lambda r: ("yes" if r["column_displacement_grows_with_ah"] else "no") + ": "
         + ", ".join(f"{v * 1e6:.2f}" for v in r["column_tip_peak_displacement_vs_ah_m"].values()) + " um"),
        ("frame damaged vs intact, peak top disp., bedrock signal",
         f"+{PAPER['frame_damaged_vs_intact_bedrock_pct']} %", pct_of("frame_damaged_vs_intact_bedrock_pct")),
        ("frame damaged vs intact, peak top acc., bedrock signal",
         f"+{PAPER['frame_acc_damaged_vs_intact_bedrock_pct']} %",
         pct_of("frame_acc_damaged_vs_intact_bedrock_pct")),
        ("frame damaged vs intact, peak top disp., surface signal",
         f"+{PAPER['frame_damaged_vs_intact_surface_pct']} %", pct_of("frame_damaged_vs_intact_surface_pct")),
        ("damaged frame: surface-driven vs bedrock-driven peak disp.", "larger",
         pct_of("surface_vs_bedrock_signal_damaged_frame_pct")),
        ("dense vs loose, damaged frame peak disp.", f"+{PAPER['dense_vs_loose_pct']} %",
         pct_of("dense_vs_loose_pct")),
    ]  # fmt: skip


def table(rows) -> str:
    """The single-run trend table as Markdown."""
    f = rows["frequencies_hz"]
    steady = rows.get("steady")
    head = "| trend | paper | ours, whole run |"
    rule = "|---|---|---|"
    if steady is not None:
        head += f" ours, steady window ({rows['steady_from_s']:.3g} s to the end) |"
        rule += "---|"
    lines = [head, rule]
    for text, paper, show in _cells(rows):
        lines.append(
            f"| {text} | {paper} | {show(rows)} |" + (f" {show(steady)} |" if steady is not None else "")
        )
    if "bedrock_start" in rows:
        lines.append("")
        lines.append(f"Bedrock start: {rows['bedrock_start']}; {rows['duration_s']:g} s per run.")
    if rows.get("preset_density"):
        lines.append("")
        lines.append(
            "The presets' measured bulk state (one packing each): "
            + density_line(rows["preset_density"])
            + "."
        )
    if f:
        lines.append("")
        lines.append(
            "Natural frequencies [Hz] next to the 20 Hz excitation: "
            + "; ".join(
                f"{k}: " + ", ".join(f"{x:.1f}" for x in v if x > 0)
                for k, v in f.items()
                if k.startswith("frame") or k == "column_ah0.0"
            )
        )
    return "\n".join(lines) + "\n"
