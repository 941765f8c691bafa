"""`make demo`: simulate the bundled models, write result files and plots into OUT_DIR.

    python tools/demo.py [OUT_DIR]

1. the thesis' 6-DoF idler system (urdf/idler_6dof.urdf), 0.2 s: speeds and mesh forces
   (thesis Figs 3.13-3.18), once with the base load and once with T1 shifted by 20 deg;
2. the 4-DoF backlash pair (urdf/gear_pair_backlash.urdf), 0.1 s (thesis Figs 3.7-3.10);
3. a short FIP phasing study on the reference timing train (urdf/timing_train_i6.urdf):
   2 speeds x 3 FIP phases, one settling and one measured engine cycle each, into
   OUT_DIR/fip-study (the full study: `engine-model study fip-phasing ...`, see README).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(out: Path) -> None:
    import engine_model as em
    from engine_model.plots import plot_run
    out.mkdir(parents=True, exist_ok=True)
    cases = [("idler_6dof", "idler_6dof.urdf", 0.2, None),
             ("idler_6dof_T1_plus20deg", "idler_6dof.urdf", 0.2, ("T1", 20.0)),
             ("gear_pair_backlash", "gear_pair_backlash.urdf", 0.1, None)]
    for stem, file, t_end, phase in cases:
        model = em.load_model(ROOT / "urdf" / file)
        if phase:
            model = model.with_load_phase(*phase)
        start = time.perf_counter()
        run = em.simulate(model, t_end=t_end)
        wall = time.perf_counter() - start
        path = out / f"{stem}.h5"
        em.save_run(run, path)
        window = (0.1, 0.2) if file.startswith("idler") else None
        pngs = plot_run(run, out, window=window, stem=stem)
        print(f"== {stem}: {t_end} s simulated in {wall:.2f} s wall")
        print(run.summary())
        print("wrote", path, *(str(p) for p in pngs), sep="\n  ")
    from engine_model.viewer import export_html
    page = out / "idler_6dof.html"
    export_html(em.load_run(out / "idler_6dof.h5"), page, exaggerate=30.0)
    print(f"wrote {page} (open it in a browser: the idler run playing, impacts flashing)")
    from engine_model.study import fip_phasing
    start = time.perf_counter()
    study = fip_phasing(ROOT / "urdf" / "timing_train_i6.urdf", [1200, 1800], [0, 36, 72],
                        out=out / "fip-study", progress=False)   # backend auto
    print(f"\n== FIP phasing study (short), {time.perf_counter() - start:.0f} s wall")
    print(study.verdict)
    print(f"demo results in {out}/ (open the PNG files; `engine-model plot` redraws them)")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "demo-output")
