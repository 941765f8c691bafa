"""Run every validation case and write validation/report.md with its figures.

    python tools/validate.py [--out DIR] [--light] [--only CASE ...] [--jobs N]

Cases (docs/validation.md): linear_free, loaded_pairs, idler, convergence, kahraman_singh,
energy. Exit status 0 when every figure of merit passes, 1 when one fails, 2 when a reference
is missing (the thesis-method peer, ../shared/baseline/thesis_method.py).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:       # the checkout: its validation/ package (not in the wheel)
    sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    from validation import CASES, ReferenceUnavailable, Settings, run_cases, write_report
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "validation",
                        help="output folder (default: validation/)")
    parser.add_argument("--light", action="store_true",
                        help="the tests' lighter variant (shorter runs, fewer sweep points)")
    parser.add_argument("--only", nargs="+", choices=list(CASES), help="run only these cases")
    parser.add_argument("--jobs", type=int, default=2,
                        help="processes for the Kahraman-Singh sweeps (default 2)")
    args = parser.parse_args(argv)
    settings = Settings(light=args.light, root=ROOT, out_dir=args.out.resolve(),
                        jobs=max(1, args.jobs))
    command = "python tools/validate.py" + (" --light" if args.light else "") + \
        (f" --only {' '.join(args.only)}" if args.only else "")

    def progress(result):
        bad = [m for m in result.merits if not m.passed]
        print(f"{result.key:<16} {len(result.merits) - len(bad)}/{len(result.merits)} pass "
              f"({result.wall_time:.1f} s)", flush=True)
        for m in bad:
            print(f"    FAIL {m.figure}: {m.quantity}: {m.value:.3g} "
                  f"(tolerance {m.tolerance_text()})", flush=True)

    start = time.perf_counter()
    try:
        results = run_cases(settings, args.only, progress)
    except ReferenceUnavailable as exc:
        print(f"validate: {exc}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - start
    path = write_report(results, settings.out_dir, command, wall, ROOT, args.light)
    failed = sum(not m.passed for r in results for m in r.merits)
    print(f"wrote {path} ({wall / 60:.1f} min): "
          + ("every figure of merit passes" if not failed else f"{failed} FAIL"))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
