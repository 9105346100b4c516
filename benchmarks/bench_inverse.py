"""Benchmark: the inverse edits (issue 12) on the female prototype with 3dfn-european-female.

Run: ``python benchmarks/bench_inverse.py [--sheets 30]``. Prints

* the same-run baseline: one plain ``move_landmarks`` edit (edit_for + apply + undo), ms;
* ``set_measurement`` per report row (to mean + 1 SD, then undone): median ms, how many rows
  reached within 0.05 (their unit), the median |Δz| of the other rows, fold-free count;
* ``fit_measurements`` of sheets of 20 rows drawn within 2 SD of the means (z ~ U(−2, 2),
  seeded): ms per sheet (median) and the ratio to the baseline, how many fitted fold-free,
  mean absolute error (mm) over all rows and over the rows off the eye (the eye rows change
  with the eye's size, not with landmark moves), against Wuhrer & Shu (2013): 1.74 mm;
* the same at 4 SD (z = ±4), the error reported as the issue asks.
"""
from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import msketch_widgets as msk  # noqa: E402
from timing import median_ms  # noqa: E402

EYE_ROWS = ("innercanthal_width", "outercanthal_width", "palpebral_fissure_length_l",
            "palpebral_fissure_length_r")


def fit_sheets(model, n, z_of, seed):
    """(ms per fit list, fold-free count, |residual| arrays per fitted sheet, names)."""
    rng = np.random.default_rng(seed)
    r = model.report()
    times, errors, ok = [], [], 0
    for _ in range(n):
        rows = rng.choice(len(r), size=min(20, len(r)), replace=False)
        sheet = {r.parameter[i]: float(r["mean"][i] + z_of(rng) * r.sd[i]) for i in rows}
        t0 = time.perf_counter()
        try:
            res = model.fit_measurements(sheet)
        except msk.EditError:
            times.append(time.perf_counter() - t0)
            continue
        times.append(time.perf_counter() - t0)
        ok += model.folded_faces().size == 0
        errors.append(res.set_index("parameter")["residual"].abs())
        model.undo()
    return np.array(times) * 1e3, ok, errors


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sheets", type=int, default=30)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    model = msk.Model("female", params="3dfn-european-female")
    names = model.landmark_names
    L0 = model.state.landmarks

    def plain_edit():
        model.apply(model.edit_for({"op": "move_landmarks",
                                    "targets": {names[0]: (L0[0] + [0.5, 0, 0]).tolist()}}))
        model.undo()
    base = median_ms(plain_edit, 20)
    print(f"baseline: one move_landmarks edit (edit_for + apply + undo): {base:.2f} ms")

    r0 = model.report()
    times, reached, dz, folds = [], 0, [], 0
    for i, p in enumerate(r0.parameter):
        value = float(r0["mean"][i] + r0.sd[i])
        t0 = time.perf_counter()
        try:
            model.set_measurement(p, value)
        except msk.EditError:
            times.append(time.perf_counter() - t0)
            folds += 1
            continue
        times.append(time.perf_counter() - t0)
        r1 = model.report()
        reached += abs(r1.value[i] - value) < 0.05
        other = np.arange(len(r0)) != i
        dz.append(np.median(np.abs(r1.z.to_numpy() - r0.z.to_numpy())[other]))
        model.undo()
    ms = np.median(times) * 1e3
    print(f"set_measurement (each of {len(r0)} rows to mean + 1 SD): {ms:.1f} ms median "
          f"({ms / base:.1f}x the plain edit); reached within 0.05: {reached}/{len(r0)}; "
          f"refused (folds): {folds}; other rows' median |dz| (worst row): {max(dz):.3f}")

    for label, z_of in (("within 2 SD", lambda g: g.uniform(-2, 2)),
                        ("at 4 SD", lambda g: 4.0 * g.choice((-1.0, 1.0)))):
        t, ok, errs = fit_sheets(model, args.sheets, z_of, seed=1)
        if errs:
            allerr = np.concatenate([e.to_numpy() for e in errs])
            off_eye = np.concatenate([e.drop([n for n in EYE_ROWS if n in e.index]).to_numpy()
                                      for e in errs])
            mae = f"MAE {allerr.mean():.3f} mm (off the eye {off_eye.mean():.3f} mm)"
        else:
            mae = "no sheet fitted"
        print(f"fit_measurements, 20-row sheets {label}: {np.median(t):.1f} ms per sheet "
              f"({np.median(t) / base:.1f}x the plain edit); fitted fold-free {ok}/"
              f"{args.sheets}; {mae}; Wuhrer & Shu 2013: 1.74 mm (2 SD: 6.4, 4 SD: 15.5)")


if __name__ == "__main__":
    main()
