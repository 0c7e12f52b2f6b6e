"""The ``sandframe`` command line."""

import argparse
import sys
from pathlib import Path


def cmd_build_fmus(args) -> int:
    from master.build import FMU_DIR, SPECS, build_fmu, fmu_path

    out_dir = Path(args.out) if args.out else FMU_DIR
    for name in args.which or list(SPECS):
        spec = SPECS[name]
        path = build_fmu(spec, fmu_path(spec, out_dir))
        print(f"built {path}")
    return 0


def cmd_info(args) -> int:
    from fmpy import read_model_description

    md = read_model_description(args.fmu)
    print(f"{md.modelName}  (FMI {md.fmiVersion}, {md.generationTool})")
    if md.description:
        print(md.description)
    rows = [
        (v.causality, v.name, v.type, "" if v.start is None else str(v.start), v.description or "")
        for v in md.modelVariables
    ]
    order = {"parameter": 0, "input": 1, "output": 2, "local": 3}
    rows.sort(key=lambda r: order.get(r[0], 9))
    w = max(len(r[1]) for r in rows)
    for causality, name, typ, start, desc in rows:
        print(f"  {causality:<10} {name:<{w}} {typ:<8} {start:<14} {desc}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sandframe", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build-fmus", help="build the FMUs into fmus/")
    p.add_argument("which", nargs="*", choices=["CrackedFrame", "SoilDeposit"], help="default: all")
    p.add_argument("--out", help="output folder (default: the project's fmus/)")
    p.set_defaults(func=cmd_build_fmus)

    p = sub.add_parser("info", help="list an FMU's variables with units")
    p.add_argument("fmu")
    p.set_defaults(func=cmd_info)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
