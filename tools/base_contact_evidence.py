"""Which base carries shear: the frictional plane against the rough base (the grains resting on it
fixed to it), side by side on one deposit shaken horizontally at increasing white-noise RMS.

    python tools/base_contact_evidence.py [--scene site_response_shear] [--out DIR]

For each base and amplitude: the base slip (the lowest free grains against the base: peak, and
over the base's own peak displacement), f1 of the SH column and its peak |H1|, f1's damping from
the ring-down. Writes base_contact.json and base_contact.md.
"""

import argparse
import json
import sys
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="site_response_shear")
    ap.add_argument("--amplitudes", default="0.3,1.0,3.0", help="white-noise RMS values [m/s2]")
    ap.add_argument("--out", default=".")
    args = ap.parse_args(argv)
    import tempfile

    import sandframe
    from master.cosim.scene import load

    rows = []
    for contact in ("rough", "plane"):
        for amp in (float(a) for a in args.amplitudes.split(",")):
            plan = load(args.scene)
            plan = plan.with_changes(soil={**plan.soil, "base_contact": contact},
                                     bedrock_x={**plan.bedrock_x, "amplitude": amp})  # fmt: skip
            with tempfile.TemporaryDirectory() as tmp:
                h = sandframe.run(plan, progress=False, out=tmp).summary["horizontal"]
            res = h["site_response"]["resonances"]
            f1 = (res.get("resonances") or [{}])[0]
            rows.append({
                "base": contact, "rms_m_s2": amp, "fixed_grains": h.get("fixed_grains"),
                "base_slip_peak_m": h["base_slip_m"]["peak"],
                "slip_over_base_peak_displacement": h["base_slip_m"]["peak_over_base_peak_displacement"],
                "f1_hz": f1.get("frequency_hz"), "f1_peak_h1": f1.get("amplitude"),
                "f1_damping_ring_down": (res.get("free_decay") or {}).get("damping_ratio"),
            })  # fmt: skip
            print(rows[-1], file=sys.stderr)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "base_contact.json").write_text(json.dumps({"scene": args.scene, "rows": rows}, indent=1))
    head = (
        "| base | RMS [m/s2] | fixed grains | peak slip [m] | slip / base displacement | f1 [Hz] | peak H1 "
    )
    lines = [head + "| f1 damping (ring-down) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        zeta = "n/a" if r["f1_damping_ring_down"] is None else f"{r['f1_damping_ring_down']:.4f}"
        cells = (r["base"], f"{r['rms_m_s2']:g}", str(r["fixed_grains"]), f"{r['base_slip_peak_m']:.3g}",
                 f"{r['slip_over_base_peak_displacement']:.3g}", f"{r['f1_hz']:.1f}",
                 f"{r['f1_peak_h1']:.3g}", zeta)  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    (out / "base_contact.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
