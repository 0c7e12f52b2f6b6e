"""A run's sway and response spectra as a Markdown table, from its summary.json.

    python tools/sway_table.py RUN_DIR > sway.md

Per structure (one column each): the peak interstorey drift ratio of each storey (between
output nodes), the top's peak sway and the peak base shear; per component: the peak spectral
acceleration (5 % damping) at the surface and at the bedrock and the period where the surface's
peaks.
"""

import json
import sys
from pathlib import Path


def psa_rows(site: dict, label: str) -> list[str]:
    rs = site.get("response_spectrum") or {}
    periods, surf, base = rs.get("period_s"), rs.get("psa_surface_m_s2"), rs.get("psa_bedrock_m_s2")
    if not (periods and surf and base):
        return []
    k = max(range(len(surf)), key=lambda i: surf[i])
    return [f"| {label} | {max(base):.3g} | {max(surf):.3g} | {periods[k]:.3g} |"]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    summary = json.loads((Path(argv[0]) / "summary.json").read_text())
    sway = summary.get("sway") or {}
    labels = list(sway)  # one column a structure (a sweep's members side by side)
    lines = ["| | " + " | ".join(labels or ["-"]) + " |", "|---|" + "---|" * max(1, len(labels))]
    n_storeys = max((len(s["peak_drift_ratio"]) for s in sway.values()), default=0)
    for j in range(n_storeys):
        cells = [
            f"{s['peak_drift_ratio'][j]:.3g}" if j < len(s["peak_drift_ratio"]) else "-"
            for s in sway.values()
        ]
        lines.append(f"| peak drift ratio, storey {j + 1} | " + " | ".join(cells) + " |")
    lines.append(
        "| top's peak sway [mm] | "
        + " | ".join(f"{s['peak_top_displacement_x_m'] * 1e3:.3g}" for s in sway.values())
        + " |"
    )
    lines.append(
        "| peak base shear [kN] | "
        + " | ".join(f"{s['peak_base_shear_n'] / 1e3:.4g}" for s in sway.values())
        + " |"
    )
    psa = psa_rows(summary.get("site_response") or {}, "vertical")
    psa += psa_rows((summary.get("horizontal") or {}).get("site_response") or {}, "horizontal")
    if psa:  # a structure on bedrock has no surface to compare
        lines += ["", "| component | bedrock peak PSA [m/s2] | surface peak PSA [m/s2] | at period [s] |",
                  "|---|---|---|---|", *psa]  # fmt: skip
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
