"""``Reporter``: parameter sets compiled once, then evaluated on landmark positions.

Compiling groups every measurement by its type (``core/measures``) into that type's index
arrays; each ``report`` call is then one vectorised evaluation per type, the quotients
(ratio rows and ``method: ratio`` normalisation), and one DataFrame construction.

Report columns (one row per parameter, bilateral rows expanded into ``_l``/``_r`` rows):

``parameter, set, side, type, landmark1, landmark2, landmark3, landmark4, axis, unit,
value, mean, sd, min, max, difference, violation, z, percentile, ok``

* ``min = mean - k·sd`` and ``max = mean + k·sd`` (k = 1 by default, as in the thesis),
  clamped by the row's type: lengths (shortest, tangential, ratios) at 0, angles to
  0–180°; signed axial distances are not clamped.
* ``difference = value - mean``; ``z = difference / sd``; ``percentile = 100·Φ(z)``.
* ``violation`` is **signed**: 0 inside ``[min, max]``, ``value - max`` (> 0) above,
  ``value - min`` (< 0) below; ``|violation|`` is the distance outside the limits.
* ``ok`` is ``violation == 0`` (False when the value cannot be computed, e.g. NaN).

The limits of each landmark are in ``core/limits.py`` (``Reporter.limits``).
"""
from __future__ import annotations

from collections import OrderedDict
from typing import Iterable, Sequence

import numpy as np
import pandas as pd

from . import limits as _limits
from . import measures
from .errors import MeasurementError
from .landmark_mesh import LandmarkMesh, as_landmark_mesh
from .measures.ratio import ratio, ratio_bounds, ratio_grad
from .measures.vectors import Axes
from .params import load_parameter_sets

REPORT_COLUMNS = ("parameter", "set", "side", "type", "landmark1", "landmark2", "landmark3",
                  "landmark4", "axis", "unit", "value", "mean", "sd", "min", "max",
                  "difference", "violation", "z", "percentile", "ok")
LANDMARK_COLUMNS = ("landmark1", "landmark2", "landmark3", "landmark4")


class Reporter:
    """Parameter sets compiled against a landmark-name list, for fast repeated reports.

    Parameters
    ----------
    sets : ParameterSet, shipped name, path, or a list of these (set names must differ).
    landmark_names : names of the rows of the ``(n_landmarks, 3)`` position arrays passed
        later (mm).
    missing : ``"raise"`` (default): a set naming a landmark not in ``landmark_names`` is a
        ``MeasurementError``; ``"drop"``: such parameters (and ratios using them) are left
        out (listed in ``dropped``).

    Compiled (read-only) attributes: ``rows`` (every measurement, helpers too, as dicts in
    set/file order; a measurement's id is its position here), ``reported`` (ids of the
    report rows, in report order) and ``quotients`` (id -> (numerator id, denominator id)
    for ratio rows and normalised lengths).
    """

    def __init__(self, sets, landmark_names: Sequence[str], *, missing: str = "raise"):
        if missing not in ("raise", "drop"):
            raise MeasurementError("missing must be 'raise' or 'drop'")
        self.sets = tuple(load_parameter_sets(sets))
        if not self.sets:
            raise MeasurementError("no parameter set given")
        names = [s.name for s in self.sets]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise MeasurementError(f"parameter sets with the same name: {sorted(dup)}")
        self.landmark_names = tuple(map(str, landmark_names))
        self.index = {n: i for i, n in enumerate(self.landmark_names)}
        if len(self.index) != len(self.landmark_names):
            raise MeasurementError("landmark names must be unique")
        self._mesh_cache: dict = {}
        self._limits_k: tuple | None = None
        self._compile(missing)

    # -- compile -----------------------------------------------------------------
    def _compile(self, missing: str) -> None:
        rows = []   # every measurement (helpers too), in set/file order
        for s in self.sets:
            for name, r in s.measurements.iterrows():
                rows.append(dict(r, name=name, set=s.name, method=s.method, base=s.base))
        types = [measures.get(r["type"]) for r in rows]
        key = {(r["set"], r["name"]): g for g, r in enumerate(rows)}
        drop = self._dropped(rows, types, key, missing)
        self.rows = tuple(rows)
        self._types = tuple(types)
        # one compiled group per landmark type: (type, measurement ids, compiled rows)
        self._groups = []
        for t in measures.TYPES.values():
            if t.of_measurements:
                continue
            ids = [g for g, u in enumerate(types) if u is t and g not in drop]
            if ids:
                self._groups.append((t, np.array(ids, dtype=np.intp),
                                     t.compile([rows[g] for g in ids], self.index)))
        self.needs_mesh = any(t.needs_mesh for t, _, _ in self._groups)
        # quotients: values[pos] = meas[num] / meas[den] (ratio rows, normalised lengths)
        self.quotients = {}
        for g, (r, t) in enumerate(zip(rows, types)):
            if g in drop:
                continue
            if t.of_measurements:
                self.quotients[g] = (key[(r["set"], r["landmark1"])],
                                     key[(r["set"], r["landmark2"])])
            elif r["method"] == "ratio" and t.length and r["name"] != r["base"]:
                self.quotients[g] = (g, key[(r["set"], r["base"])])
        q = np.array([(p, n, d) for p, (n, d) in self.quotients.items()],
                     dtype=np.intp).reshape(-1, 3)
        self._quotient = q[:, 0], q[:, 1], q[:, 2]
        # report rows
        rep = [g for g, r in enumerate(rows) if g not in drop and not r["helper"]]
        self.reported = np.array(rep, dtype=np.intp)
        self._mean = np.array([rows[i]["mean"] for i in rep], dtype=float)
        self._sd = np.array([rows[i]["sd"] for i in rep], dtype=float)
        by_type: dict = {}
        for r_i, g in enumerate(rep):
            by_type.setdefault(types[g], []).append(r_i)
        self._clamps = [(t, np.array(r, dtype=np.intp)) for t, r in by_type.items()]
        static = {
            "parameter": [rows[i]["name"] for i in rep],
            "set": [rows[i]["set"] for i in rep],
            "side": [rows[i]["side"] for i in rep],
            "type": [rows[i]["type"] for i in rep],
            "landmark1": [rows[i]["landmark1"] for i in rep],
            "landmark2": [rows[i]["landmark2"] for i in rep],
            "landmark3": [rows[i]["landmark3"] or None for i in rep],
            "landmark4": [rows[i]["landmark4"] or None for i in rep],
            "axis": [_axis_label(rows[i]) for i in rep],
            "unit": [rows[i]["unit"] for i in rep],
        }
        # pandas converts object columns on construction; do it once and reuse the arrays
        frame = pd.DataFrame({c: np.array(v, dtype=object) for c, v in static.items()})
        self._static = {c: frame[c].array for c in frame.columns}
        self.dropped = tuple(f"{rows[i]['set']}/{rows[i]['name']}" for i in sorted(drop))

    def _dropped(self, rows, types, key, missing) -> set[int]:
        """Ids of measurements naming absent landmarks, and of quotients using them."""
        drop: set[int] = set()
        absent: list[str] = []
        for g, (r, t) in enumerate(zip(rows, types)):
            if t.of_measurements:
                continue
            for c in LANDMARK_COLUMNS:
                v = r[c]
                if isinstance(v, str) and v and v not in self.index:
                    drop.add(g)
                    absent.append(f"{r['set']}/{r['name']}: {v}")
        if absent and missing == "raise":
            raise MeasurementError("landmarks missing from the positions: "
                                   + "; ".join(absent[:12]) + (" …" if len(absent) > 12 else ""))
        for g, (r, t) in enumerate(zip(rows, types)):
            if t.of_measurements and (key[(r["set"], r["landmark1"])] in drop
                                      or key[(r["set"], r["landmark2"])] in drop):
                drop.add(g)
        for g, (r, t) in enumerate(zip(rows, types)):
            if r["method"] == "ratio" and g not in drop and t.length and r["name"] != r["base"] \
                    and key[(r["set"], r["base"])] in drop:
                drop.add(g)
        return drop

    # -- evaluation ----------------------------------------------------------------
    @property
    def n_parameters(self) -> int:
        return len(self.reported)

    @property
    def has_tangential(self) -> bool:
        """True when a compiled measurement needs the body mesh (``mesh=``)."""
        return self.needs_mesh

    def positions(self, P) -> np.ndarray:
        """``P`` as a finite float ``(n_landmarks, 3)`` array, mm; ``MeasurementError``
        otherwise (also for values that are not numbers or too large for a float)."""
        try:
            P = np.asarray(P, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise MeasurementError(f"positions must be ({len(self.landmark_names)}, 3) "
                                   "numbers (mm)") from None
        if P.shape != (len(self.landmark_names), 3):
            raise MeasurementError(f"positions must be ({len(self.landmark_names)}, 3), "
                                   f"got {P.shape}")
        if not np.isfinite(P).all():
            bad = self.landmark_names[int(np.flatnonzero(~np.isfinite(P).all(axis=1))[0])]
            raise MeasurementError(f"position of landmark {bad!r} is not finite")
        return P

    def landmark_mesh(self, mesh) -> LandmarkMesh | None:
        """``mesh`` as a LandmarkMesh (cached per reporter), None when no type needs one."""
        if not self.needs_mesh:
            return None
        return as_landmark_mesh(mesh, self._mesh_cache, self.landmark_names)

    def measurements(self, positions, mesh=None) -> np.ndarray:
        """(n_measurements,) values of every compiled measurement (helpers too), before
        quotients; NaN for quotient-only and dropped rows."""
        P = self.positions(positions)
        out = np.full(len(self.rows), np.nan)
        lm = self.landmark_mesh(mesh)
        for t, ids, compiled in self._groups:
            out[ids] = t.values(compiled, P, lm)
        return out

    def finals(self, meas: np.ndarray) -> np.ndarray:
        """``measurements`` with the quotients applied (ratio rows, normalised lengths)."""
        pos, num, den = self._quotient
        if len(pos):
            meas = meas.copy()
            meas[pos] = ratio(meas[num], meas[den])
        return meas

    def values(self, positions, mesh=None) -> np.ndarray:
        """Reported values (one per report row), ratios applied."""
        return self.finals(self.measurements(positions, mesh))[self.reported]

    def limits_of(self, k: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) arrays of the report rows for tolerance ``k`` standard deviations,
        clamped by each row's type (computed once per k)."""
        try:
            k = float(k)
        except (TypeError, ValueError, OverflowError):
            raise MeasurementError(f"k must be a finite number >= 0, got {k!r}") from None
        if not np.isfinite(k) or k < 0:
            raise MeasurementError(f"k must be a finite number >= 0, got {k!r}")
        hit = self._limits_k
        if hit is not None and hit[0] == k:
            return hit[1], hit[2]
        lo = self._mean - k * self._sd
        hi = self._mean + k * self._sd
        for t, r in self._clamps:
            lo[r], hi[r] = t.clamp(lo[r], hi[r])
        lo.setflags(write=False)
        hi.setflags(write=False)
        self._limits_k = (k, lo, hi)
        return lo, hi

    def report_arrays(self, positions, k: float = 1.0, mesh=None) -> dict[str, np.ndarray]:
        """The numeric report columns as arrays (no DataFrame): value, mean, sd, min, … ok."""
        return self.judge(self.values(positions, mesh), k)

    def judge(self, values, k: float = 1.0) -> dict[str, np.ndarray]:
        """The numeric report columns for ``values`` (n_parameters,) or a batch of them
        (B, n_parameters): value, mean, sd, min, max, difference, violation, z, percentile,
        ok, each of the shape of ``values`` (the caller's own arrays)."""
        v = np.asarray(values, dtype=float)
        lo, hi = self.limits_of(k)
        mean, sd = self._mean, self._sd
        viol = np.where(v > hi, v - hi, np.where(v < lo, v - lo, 0.0))
        viol = np.where(np.isnan(v), np.nan, viol)
        z = (v - mean) / sd
        from scipy.special import ndtr  # imported on first use: keeps the package import light
        # copies of the compiled arrays: a report is the caller's to change
        def full(a):
            return np.broadcast_to(a, v.shape).copy()
        return {"value": v, "mean": full(mean), "sd": full(sd), "min": full(lo),
                "max": full(hi),
                "difference": v - mean, "violation": viol, "z": z,
                "percentile": ndtr(z) * 100.0, "ok": viol == 0.0}

    # -- a batch of landmark configurations (core/batch.py) ------------------------------
    @property
    def parameter_columns(self) -> dict:
        """The report's non-numeric columns (parameter, set, side, type, landmark1..4, axis,
        unit), one entry per report row (read-only: copy before changing)."""
        return dict(self._static)

    def values_batch(self, positions, meshes=None) -> np.ndarray:
        """(B, n_parameters) reported values of a batch of positions (B, n_landmarks, 3) mm.

        Each landmark type is evaluated once for the whole batch, on the flattened positions
        (B·n_landmarks, 3) with its compiled landmark indices offset per sample, so every
        value is computed by the same operations as ``values`` (bit-identical). A type whose
        compiled rows are not index arrays and ``Axes`` (tangential; a plug-in) is evaluated
        per sample. ``meshes``: one ``mesh=`` argument per sample (as for ``values``), needed
        only when a set has tangential rows.
        """
        P = np.asarray(positions, dtype=float)
        n_lm = len(self.landmark_names)
        if P.ndim != 3 or P.shape[1:] != (n_lm, 3):
            raise MeasurementError(f"a batch of positions must be (B, {n_lm}, 3), got {P.shape}")
        B = len(P)
        if self.needs_mesh:
            if meshes is None:
                raise MeasurementError("these parameter sets have tangential (surface) "
                                       "rows: give one mesh per sample")
            meshes = list(meshes)
            if len(meshes) != B:
                raise MeasurementError(f"{len(meshes)} meshes for {B} samples")
        out = np.full((B, len(self.rows)), np.nan)
        flat = P.reshape(B * n_lm, 3)
        for t, ids, compiled in self._groups:
            tiled = _batched(compiled, B, n_lm)
            if tiled is not None and not t.needs_mesh:
                out[:, ids] = t.values(tiled, flat).reshape(B, len(ids))
                continue
            for b in range(B):   # surface distances: one geodesic solve per mesh
                lm = self.landmark_mesh(meshes[b]) if t.needs_mesh else None
                out[b, ids] = t.values(compiled, P[b], lm)
        pos, num, den = self._quotient
        if len(pos):
            out[:, pos] = ratio(out[:, num], out[:, den])
        return out[:, self.reported]

    def report(self, positions, k: float = 1.0, mesh=None) -> pd.DataFrame:
        """The report DataFrame (see module docstring for the columns), the caller's own."""
        data = {c: a.copy() for c, a in self._static.items()}   # pandas would alias them
        data.update(self.report_arrays(positions, k, mesh))
        return pd.DataFrame(data, copy=False)

    # -- what the limits need ----------------------------------------------------------
    def gradients(self, positions, mesh=None) -> dict[int, list[tuple[int, np.ndarray]]]:
        """Measurement id -> [(landmark index, d value / d position (3,))] for every compiled
        landmark measurement (before quotients); a landmark used twice appears once."""
        P = self.positions(positions)
        lm = self.landmark_mesh(mesh)
        grads: dict[int, list] = {}
        for t, ids, compiled in self._groups:
            lid, g = t.gradients(compiled, P, lm)
            for k, gi in enumerate(ids):
                grads[int(gi)] = _merge(zip(lid[k].tolist(), g[k]))
        return grads

    def quotient_gradients(self, gi: int, meas, final, grads):
        """[(landmark index, gradient)] of quotient ``gi`` (chain rule), and the landmark
        index sets of its numerator and denominator."""
        n_id, d_id = self.quotients[gi]
        gn, gd = grads.get(n_id, []), grads.get(d_id, [])
        dn, dd = ratio_grad(final[gi], meas[d_id], np.array([g for _, g in gn]).reshape(-1, 3),
                            np.array([g for _, g in gd]).reshape(-1, 3))
        parts = [(li, g) for (li, _), g in zip(gn, dn)] + [(li, g) for (li, _), g in zip(gd, dd)]
        return _merge(parts), {li for li, _ in gn}, {li for li, _ in gd}

    def region(self, gi: int, li: int, lo: float, hi: float, P, mesh=None) -> dict:
        """Exact region of landmark ``li`` keeping measurement ``gi`` within [lo, hi] (the
        measurement's type decides; ``{'kind': 'none'}`` when ``li`` is not used once)."""
        r = self.rows[gi]
        ids = [self.index[x] if isinstance(x, str) and x else -1
               for x in (r[c] for c in LANDMARK_COLUMNS)]
        if sum(1 for i in ids if i == li) != 1:
            return {"kind": "none"}
        return self._types[gi].region(r, ids, li, lo, hi, P, mesh)

    def quotient_region(self, gi: int, li: int, lo: float, hi: float, P, meas, in_num,
                        in_den, mesh=None) -> dict:
        """Exact region of landmark ``li`` for quotient ``gi``: its numerator's (or
        denominator's) region with the bounds scaled; none if ``li`` is on both sides."""
        n_id, d_id = self.quotients[gi]
        if li in in_num and li in in_den:
            return {"kind": "none"}
        of_num = li in in_num
        b = ratio_bounds(lo, hi, meas[n_id], meas[d_id], of_numerator=of_num)
        return self.region(n_id if of_num else d_id, li, *b, P, mesh)

    def limits(self, positions, k: float = 1.0, mesh=None, *, iterations: int = 100,
               only: Iterable[str] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
        """(per parameter-and-landmark limits, per landmark limits) DataFrames
        (``core/limits.py``).

        ``only``: landmark names to compute the limits of (default: every landmark a reported
        parameter uses); ``iterations``: cap on Dykstra sweeps for the move.
        """
        P = self.positions(positions)
        per_param = _limits.parameter_limits(self, P, k, mesh, only)
        return per_param, _limits.landmark_limits(per_param, P, self.landmark_names, iterations)


def _batched(compiled, B: int, n_lm: int):
    """``compiled`` for B samples stacked as (B·n_lm, 3) positions: landmark index arrays
    (n, …) become (B·n, …) with sample b's offset by b·n_lm, ``Axes`` rows are repeated;
    None when ``compiled`` holds anything else."""
    parts = compiled if isinstance(compiled, tuple) else (compiled,)
    offset = (np.arange(B, dtype=np.intp) * n_lm)
    out = []
    for c in parts:
        if isinstance(c, np.ndarray) and c.dtype.kind in "iu":
            shifted = offset.reshape((B,) + (1,) * c.ndim) + c[None]
            out.append(shifted.reshape((B * len(c),) + c.shape[1:]))
        elif isinstance(c, Axes):
            out.append(Axes(np.tile(c.rows, (B, 1))))
        else:
            return None
    return tuple(out) if isinstance(compiled, tuple) else out[0]


def _axis_label(r) -> str | None:
    a = r["axis"]
    if not a:
        return None
    if r["axis_sign"] < 0:  # mirrored right copy of a bilateral x row
        return a[1:] if a.startswith("-") else "-" + a.lstrip("+")
    return a


def _merge(parts) -> list[tuple[int, np.ndarray]]:
    """Sum the gradients of a landmark listed more than once (first-appearance order)."""
    acc: dict[int, np.ndarray] = OrderedDict()
    for li, gv in parts:
        acc[li] = acc[li] + gv if li in acc else np.array(gv, dtype=float)
    return list(acc.items())
