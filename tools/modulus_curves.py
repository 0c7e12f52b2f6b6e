"""G/G_max and damping against shear strain from a finished modulus_reduction study.

    sandframe study modulus_reduction            # 64 members: 8 amplitudes x 8 seeds
    python tools/modulus_curves.py runs/modulus_reduction-study [--out DIR]

Writes modulus.json, modulus.md (the table) and modulus.png (against Darendeli and the
Seed-Idriss sand range, from pystrata: the crosscheck extra) into the study folder or DIR.
"""

import argparse
import sys
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", help="the study folder (runs/modulus_reduction-study)")
    ap.add_argument("--out", help="where to write (default: the study folder)")
    args = ap.parse_args(argv)
    from master.studies.modulus import write
    from sandframe_common.errors import ConfigError

    try:
        result = write(Path(args.study), Path(args.out) if args.out else None)
    except ConfigError as err:
        print(f"modulus_curves: {err}", file=sys.stderr)
        return 2
    from master.studies.modulus import table

    print(table(result), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
