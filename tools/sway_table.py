"""A run's sway and response spectra as a Markdown table, from its summary.json.

    python tools/sway_table.py RUN_DIR > sway.md

Per structure: the peak interstorey drift ratio of each storey (between output nodes), the top's
peak sway and the peak base shear; per component: the peak spectral acceleration (5 % damping)
at the surface and at the bedrock and the period where the surface's peaks.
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
    lines = ["| structure | storey | peak drift ratio |", "|---|---|---|"]
    for label, s in (summary.get("sway") or {}).items():
        for j, d in enumerate(s["peak_drift_ratio"], start=1):
            lines.append(f"| {label} | {j} | {d:.3g} |")
        lines.append(f"| {label} | top sway [m] | {s['peak_top_displacement_x_m']:.3g} |")
        lines.append(f"| {label} | base shear [kN] | {s['peak_base_shear_n'] / 1e3:.4g} |")
    psa = psa_rows(summary.get("site_response") or {}, "vertical")
    psa += psa_rows((summary.get("horizontal") or {}).get("site_response") or {}, "horizontal")
    if psa:  # a structure on bedrock has no surface to compare
        lines += ["", "| component | bedrock peak PSA [m/s2] | surface peak PSA [m/s2] | at period [s] |",
                  "|---|---|---|---|", *psa]  # fmt: skip
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
