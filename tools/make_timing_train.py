"""Write the open reference engine's timing gear train: urdf/timing_train_i6.urdf and its tables.

The source: urdf/timing_train_i6.toml (the train specification, checked first; every number:
docs/timing-train.md), built by engine_model/reference_engine, which also writes the tables.
Outputs (paths relative to the project, or to --out):
    urdf/timing_train_i6.urdf
    torques/crank_speed_<rpm>.csv   crank speed fluctuation vs crank angle (720 deg), per speed
    torques/fip_<rpm>.csv           FIP torque vs FIP gear angle (90 deg), per speed
    torques/coolant_<rpm>.csv       coolant pump torque vs its angle (360 deg), per speed
    torques/gas_exhaust_<rpm>.csv   gas force on an exhaust valve group vs cam angle, per speed
    torques/cam_intake.csv, torques/cam_exhaust.csv   cam lift vs cam angle (360 deg)
for the speeds 600..2000 rpm in 100 rpm steps.

Run: python tools/make_timing_train.py [--check] [--markdown] [--out DIR]
     (--check: compare with the committed files instead of writing; --markdown: print the
     parameter tables of docs/timing-train.md)
"""
from __future__ import annotations

import argparse
from pathlib import Path

from engine_model.spec import SpecError, read_spec

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "urdf" / "timing_train_i6.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    parser.add_argument("--markdown", action="store_true", help="print the parameter tables")
    parser.add_argument("--out", type=Path, default=ROOT,
                        help="project folder to write into or check (default: the checkout)")
    args = parser.parse_args()
    try:
        read_spec(SOURCE, shown=str(SOURCE.relative_to(ROOT)))
    except SpecError as exc:
        raise SystemExit(str(exc)) from None
    # the reference engine reads the spec when it loads: only once it is known to be good
    from engine_model.reference_engine import out_of_date, outputs, write_outputs
    from engine_model.reference_engine.markdown import markdown
    if args.markdown:
        print(markdown())
        return
    files = outputs()
    if args.check:
        stale = out_of_date(args.out, files)
        if stale:
            raise SystemExit("out of date: " + ", ".join(str(p) for p in stale))
        print(f"{len(files)} files up to date")
    else:
        write_outputs(args.out, files)
        print(f"wrote {len(files)} files")


if __name__ == "__main__":
    main()
