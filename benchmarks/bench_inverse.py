"""Benchmark: the inverse edits (issue 12) on the female prototype with 3dfn-european-female.

Run: ``python benchmarks/bench_inverse.py [--sheets 30] [--samples 100]`` (``OMP_NUM_THREADS=1``
on a shared machine: these are small dense solves). Prints

* the same-run baseline: one plain ``move_landmarks`` edit (edit_for + apply + undo), ms;
* ``set_measurement`` per report row (to mean + 1 SD, then undone): median ms, how many rows
  reached within 0.05 (their unit), the median |Δz| of the other rows, fold-free count;
* ``normalise()`` on three sets: the largest |z| after, fold-free, ms;
* ``fit_measurements`` of sheets of 20 rows drawn within 2 SD of the means (z ~ U(−2, 2),
  seeded; a bilateral pair gets one value: the model is symmetric): ms per sheet (median)
  and the ratio to the baseline, how many fitted fold-free, mean absolute error (mm) over
  all rows, over the rows off the eye and the lips' midline (rows that independent draws
  make inconsistent: ex–ex, en–en and en–ex have two degrees of freedom, sn–sts ≈ sn–ls +
  ls–sts), the share of rows within 1 and 2 mm (ISO 20685-1 allows 1–2 mm on the head),
  against Wuhrer & Shu (2013): 1.74 mm;
* for those sheets, the free-mesh floor: the error of the best SD-weighted fit by landmarks
  free of every rule but symmetry (``inverse.free_floor``), which no fit can beat (the
  inconsistency independent draws build in); weighting the rows per mm instead of per SD
  (ISO 20685-1's tolerances are one figure for every head row) was measured no better;
* the same at 4 SD (z = ±4), the error reported, and whether the > 3 SD warning came;
* sheets the model can reach (the best fit of an inconsistent sheet is not zero error):
  20 rows measured on the figure fitted to a sheet of every row drawn within 2 SD;
* the body set fitted to real people: ANSUR II women (White, 18–25) from the raw data beside
  the checkout (``../shared/reference/ansur2_raw``, skipped if absent): MAE (Wuhrer & Shu:
  1.10 mm for real people), rows within ISO 20685-1's 4 mm (heights, breadths) / 5 mm
  (segment lengths, depths);
* the mean faces of two populations the project does not ship (``tests/data``): rows within
  0.5 SD, fold-free, ms;
* ``sample_models`` on the body set: fold-free count and the fitted figures' correlations
  against the shipped ANSUR II matrix.
"""
from __future__ import annotations

import argparse
import importlib.util
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import msketch_widgets as msk  # noqa: E402
from msketch_widgets.core import inverse  # noqa: E402
from msketch_widgets.core.sampling import correlations, sample_sheets  # noqa: E402
from msketch_widgets.core.symmetry import side_of, twin_name  # noqa: E402
from timing import median_ms  # noqa: E402

EYE_ROWS = ("innercanthal_width", "outercanthal_width", "palpebral_fissure_length_l",
            "palpebral_fissure_length_r")
LIP_MIDLINE_ROWS = ("philtral_length", "upper_lip_height", "upper_vermilion_height")


def sheet_of(r, rows, z_of, rng):
    """{parameter: value} for report rows ``rows`` of report ``r``, z from ``z_of(rng)``,
    one z per bilateral pair."""
    z = {}
    return {r.parameter[i]: float(r["mean"][i] + z.setdefault(
        twin_name(r.parameter[i]) if side_of(r.parameter[i]) == "r" else r.parameter[i],
        z_of(rng)) * r.sd[i]) for i in rows}


def measured_sheets(model, r0, n, rng):
    """``n`` sheets of 20 rows measured on the model itself after a fit to a sheet of every
    row drawn within 2 SD: shapes the model can take, so consistent by construction."""
    sheets = []
    for _ in range(n):
        model.fit_measurements(sheet_of(r0, range(len(r0)), lambda g: g.uniform(-2, 2), rng))
        r = model.report()
        model.undo()
        rows = rng.choice(len(r), size=min(20, len(r)), replace=False)
        sheets.append({r.parameter[i]: float(r.value[i]) for i in rows})
    return sheets


def fit_sheets(model, sheets):
    """(ms per fit array, fold-free count, |residual| Series per fitted sheet, warned count,
    mean |residual_sd| over all fitted rows)."""
    times, errors, ok, warned, z = [], [], 0, 0, []
    for sheet in sheets:
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                res = model.fit_measurements(sheet)
            except msk.EditError:
                times.append(time.perf_counter() - t0)
                continue
        times.append(time.perf_counter() - t0)
        warned += any("more than 3 SD" in str(w.message) for w in caught)
        ok += model.folded_faces().size == 0
        errors.append(res.set_index("parameter")["residual"].abs())
        z.append(res["residual_sd"].abs().to_numpy())
        model.undo()
    return np.array(times) * 1e3, ok, errors, warned, float(np.concatenate(z).mean())


def floor_words(model, sheets):
    """Words for the free-mesh floor of ``sheets`` (``inverse.free_floor``): the MAE (mm)
    and mean |z| no fit can beat, the sheets' own inconsistency."""
    res = [inverse.free_floor(model, inverse.read_sheet(model.reporter, s, symmetric=True))
           for s in sheets]
    sd = inverse.population(model.reporter)[1]
    z = [r / sd[sorted(inverse.read_sheet(model.reporter, s, symmetric=True))]
         for r, s in zip(res, sheets)]
    return (f"free-mesh floor (best SD-weighted fit, landmarks free but symmetric): MAE "
            f"{np.abs(np.concatenate(res)).mean():.3f} mm, mean |z| "
            f"{np.abs(np.concatenate(z)).mean():.3f}")


def mae_words(errs, dependent=()):
    if not errs:
        return "no sheet fitted"
    allerr = np.concatenate([e.to_numpy() for e in errs])
    words = f"MAE {allerr.mean():.3f} mm"
    if dependent:
        off = np.concatenate([e.drop([n for n in dependent if n in e.index]).to_numpy()
                              for e in errs])
        words += f" (off the eye and lip-midline rows {off.mean():.3f} mm)"
    return words + (f"; rows within 1 mm {np.mean(allerr <= 1):.0%}, 2 mm "
                    f"{np.mean(allerr <= 2):.0%}, 4 mm {np.mean(allerr <= 4):.0%}, "
                    f"5 mm {np.mean(allerr <= 5):.0%}")


def real_people(n, seed):
    """Sheets of ``n`` ANSUR II women (White, 18-25) for ansur2-body-female, or None."""
    tool_path = Path(__file__).resolve().parents[1] / "tools" / "ansur2_correlations.py"
    spec = importlib.util.spec_from_file_location("ansur2_correlations", tool_path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    raw = Path(__file__).resolve().parents[2] / "shared/reference/ansur2_raw" / \
        tool.RAW_FILES["female"]
    if not raw.is_file():
        return None
    root = tool_path.parents[1]
    columns = tool.set_columns(root / "params" / "ansur2-body-female.csv")
    people = tool.group_of(tool.read_raw(raw)).sample(n, random_state=seed)
    sheets = []
    for _, person in people.iterrows():
        sheet = {}
        for name, col in zip(columns["parameter"], columns["column"]):
            for side in ("l", "r") if "{s}" in name else ("",):
                sheet[name.replace("{s}", side)] = float(person[col])
        sheets.append(sheet)
    return sheets


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sheets", type=int, default=30)
    ap.add_argument("--samples", type=int, default=100)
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

    for sets in ("3dfn-european-female", "ansur2-body-female", "canon-figure-drawing"):
        m = msk.Model("female", params=sets)
        t0 = time.perf_counter()
        m.normalise()
        ms = (time.perf_counter() - t0) * 1e3
        print(f"normalise() with {sets}: max |z| after {m.report()['z'].abs().max():.3f}, "
              f"folded faces {m.folded_faces().size}, {ms:.0f} ms")

    dependent = EYE_ROWS + LIP_MIDLINE_ROWS
    for label, z_of in (("within 2 SD", lambda g: g.uniform(-2, 2)),
                        ("at 4 SD", lambda g: 4.0 * g.choice((-1.0, 1.0)))):
        rng = np.random.default_rng(1)
        sheets = [sheet_of(r0, rng.choice(len(r0), size=min(20, len(r0)), replace=False),
                           z_of, rng) for _ in range(args.sheets)]
        t, ok, errs, warned, z = fit_sheets(model, sheets)
        print(f"fit_measurements, 20-row sheets {label} (independent rows, so inconsistent): "
              f"{np.median(t):.1f} ms per sheet ({np.median(t) / base:.1f}x the plain edit; "
              f"slowest {t.max():.0f} ms); fitted fold-free {ok}/{args.sheets}; warned > 3 SD: "
              f"{warned}; {mae_words(errs, dependent)}; mean |z| {z:.3f}; Wuhrer & Shu 2013: "
              "1.74 mm (2 SD: 6.4, 4 SD: 15.5)")
        print(f"  the same sheets' {floor_words(model, sheets)}")

    sheets = measured_sheets(model, r0, args.sheets, np.random.default_rng(3))
    t, ok, errs, warned, z = fit_sheets(model, sheets)
    print(f"fit_measurements, 20-row sheets measured on fitted figures (feasible: drawn within "
          f"2 SD, fitted, measured): {np.median(t):.1f} ms per sheet; fitted fold-free "
          f"{ok}/{args.sheets}; {mae_words(errs, dependent)}; mean |z| {z:.3f}")

    body = msk.Model("female", params="ansur2-body-female")
    people = real_people(args.sheets, seed=2)
    if people is None:
        print("real people: ANSUR II raw data not beside the checkout, skipped")
    else:
        t, ok, errs, warned, _ = fit_sheets(body, people)
        within = sum(bool((e <= np.where(e.index.str.contains("_length|_depth"), 5.0, 4.0))
                          .all()) for e in errs)
        print(f"fit_measurements, {len(people)} ANSUR II women (all {len(people[0])} rows each): "
              f"{np.median(t):.0f} ms per sheet (slowest {t.max():.0f}); fold-free "
              f"{ok}/{len(people)}; warned > 3 SD: {warned}; {mae_words(errs)}; women with "
              f"every row within ISO 20685-1 (4 mm heights and breadths, 5 mm lengths and "
              "depths): "
              f"{within}/{len(errs)}; Wuhrer & Shu 2013 (real people): 1.10 mm")

    data = Path(__file__).resolve().parents[1] / "tests" / "data"
    for name in ("farkas2005-east-asian-male", "hk-chinese-3d-male"):
        m = msk.Model("male", params=str(data / f"{name}.csv"))
        r = m.report()
        t0 = time.perf_counter()
        res = m.fit_measurements(dict(zip(r.parameter, r["mean"])))
        ms = (time.perf_counter() - t0) * 1e3
        within = (res["residual_sd"].abs() <= 0.5).mean()
        print(f"fit to the mean face of {name} (not shipped): rows within 0.5 SD {within:.0%} "
              f"(goal 90 %), largest |residual| {res['residual_sd'].abs().max():.2f} SD, "
              f"folded faces {m.folded_faces().size}, {ms:.0f} ms")

    t0 = time.perf_counter()
    samples = msk.sample_models(args.samples, params="ansur2-body-female", seed=0)
    ms = (time.perf_counter() - t0) * 1e3 / args.samples
    known = correlations("ansur2-body-female")
    names = [n.replace("{s}", "l") for n in known.index]
    values = np.array([s.report().set_index("parameter").loc[names, "value"].to_numpy()
                       for s in samples])
    dr = np.abs(np.corrcoef(values, rowvar=False) - known.to_numpy())
    drawn = np.array([sh.set_index("parameter").loc[names, "value"].to_numpy() for sh in
                      sample_sheets(samples[0].reporter, args.samples, seed=0)])
    dr_drawn = np.abs(np.corrcoef(drawn, rowvar=False) - known.to_numpy())
    mean, sd = (samples[0].report().set_index("parameter").loc[names, c].to_numpy()
                for c in ("mean", "sd"))
    off = 100 * (values.mean(axis=0) - mean) / mean
    ratio = values.std(axis=0, ddof=1) / sd
    print(f"sample_models({args.samples}, ansur2-body-female): {ms:.0f} ms per sample; fold-"
          f"free {sum(s.folded_faces().size == 0 for s in samples)}/{args.samples}; fitted "
          f"figures' correlations vs ANSUR II: mean |dr| {dr.mean():.3f}, max {dr.max():.3f} "
          f"(the drawn sheets' own, the sampling error at this n: {dr_drawn.mean():.3f}); "
          f"rows' means {off.min():+.1f} … {off.max():+.1f} % off (goal 1 %), SDs × "
          f"{ratio.min():.2f} … {ratio.max():.2f} (goal 0.95 … 1.05)")


if __name__ == "__main__":
    main()
