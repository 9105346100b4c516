"""Inverse edits: report values in, one ``move_landmarks`` Edit out (issue 12).

A request is a set of report rows with target values. The variables ``q`` are the
requested positions (n_rep, 3) mm of every landmark, one per group that moves together
(coincident landmarks, mirrored twins when symmetric; the eye landmarks of an ``en`` only
follow it: moved alone along the eyeball they fold the lids), and, when the report uses an
eye landmark, the eyes' sizes (as radii, mm: ``EYE_RADIUS_MM`` × scale; one for both eyes
when they mirror), which the same edit sets, and when it uses a lid landmark (ps, pi), that
lid's opening (the edit's ``lids``: the lid turned over the eyeball; as mm of arc on a
sphere of ``EYE_RADIUS_MM``): with the lids only riding the eye, ps–pi changed with the
eye's size alone (Hong Kong Chinese men: ps–pi 2.2 SD short, ex–en 1.6 SD long; with the
openings every row within 0.1 SD). ``T`` (n_lm·3, n_var) is what the edit does to
every landmark per unit of ``q`` (the eye sphere, planes and volumes included), probed
through ``model.edit_for``. Damped Gauss–Newton: each step ``dq`` solves (normal equations)

    min  W·Σ_t ((v_t + J_t·T·dq − target_t) / sd_t)²     requested rows (z units)
       + μ·Σ_o ((v_o + J_o·T·dq − v0_o) / sd_o)²         every other row held softly
       + σ·|G·(x + T·dq − L_base)|²                       near landmarks move alike
       + γ·|M·C·(x + T·dq − L_base)|²                     segment groups move as one
       + λ·|S·(x + T·dq − L_base)|² + |Λ·(q + dq − q_base)|²   move little (mm²)

with ``S`` (n_lm,) a weight per landmark (1 until a step folds near it), ``Λ`` (n_var,)
√λ per variable but √``EYE_SIZE_WEIGHT`` for an eye's radius, ``J`` (n_rows,
n_lm·3) the Jacobian of the report values (``Reporter.gradients``, the quotients by the
chain rule) at the landmarks ``x`` the last step's edit gave, and ``G``
(per axis: ``D`` (n_edges, n_lm) of ``_neighbour_differences``) the differences of each
landmark's move from its ``NEIGHBOURS`` nearest landmarks' per ``STRAIN_MM`` apart (a
strain), nearest along the body surface (``surface_distances``: by straight distance the
elbow's neighbours in the A pose were the waist's landmarks), and ``C`` (per axis, masked
by ``M``: ``_group_deviations``) each landmark's move apart from its segment group's mean,
for the groups the request reaches beyond (a face sheet reshapes the head, it does not move
it). The deformer's coarse layer (``core/segments.py``) carries a group's rigid translation
exactly and fold-free (P, a partition of unity), but only the move all of the group's
landmarks share (per axis the least), and the landmark fields carry the rest: a head rising
120 mm whose lips a body sheet does not name kept its lips behind, so the coarse layer rose
12 mm and the fields folded near the ear; with the term the head rises as one. Without
``σ`` a far request moved the requested landmarks alone: normalise to ANSUR II raised tragion 54 mm past the ear
around it and sellion 7 mm past nasion (folded); with it the head rises as a whole. Each
step is an edit made through the model's own path (``model.edit_for({"op":
"move_landmarks", …})``) and the next starts from the landmarks it gave. A step that does
not lower the objective is damped (Levenberg–Marquardt, ``H + δ·diag H``) and tried again:
an inconsistent sheet (sn–sts longer than sn–ls + ls–sts) made the plain Gauss–Newton step
throw labiale superius 128 mm. A step that lowers it but folds a triangle
(``model.breach``) is cut to its longest fold-free fraction (bisection, to 1/8), and the
landmarks it folds near (``Breach.near`` and what moves with it) weigh ``STIFFEN`` × more in
the move term from then on (``STIFFENINGS`` times at most), so the next steps carry the
request elsewhere; when no fraction is fold-free the step is solved again with them so
weighted, or, past ``STIFFENINGS``, the solve stops there. Damping a folding step instead
turned it toward single landmarks (folds near nasion) and stalled: ANSUR II women fitted to
28 mm MAE, normalise to ANSUR II men at |z| 3.7. The caller applies the last edit (``model.apply``):
fold guard and undo hold.

A request that reaches beyond every segment group (a body sheet) first tries the whole
figure stretched vertically about the floor (``_stretch_step``: the factor that best fits
every row, the unrequested at their values), kept when it lowers the cost fold-free: a
stretch of ×1.15 folds nothing, while steps cut at their first fold took a tall woman
only part of the way (30 ANSUR II women, ``benchmarks/bench_inverse.py``, with the floor
contact and the hip joint of the coarse layer: MAE 0.93 → 0.13 mm, 29 of 30 with every row
within ISO 20685-1 in both; the 1822 mm woman 58 → 4 mm short in stature; 1,000 samples of
the body set: SDs × 0.93–1.01 → 0.94–1.01, correlations' mean |dr| 0.021 → 0.018).

What still stops a body fit short: that woman (233 mm taller than the prototype) ends with
her biacromial breadth 9.7 mm and iliocristale height 6.6 mm off. Before the stretch (and
the floor contact), stiffening a folding landmark's move apart from its group instead of
its whole move (so its group still carries it) was measured: 28 of 30 within ISO but the
tall woman 44 mm short (32 before); both: the same 28, MAE 1.21 mm; neither kept. Targets
beyond ``constraints.MAX_MOVE_MM`` (300 mm) from rest are refused. The residual table says
by how much a fit fell short.

Plausible range: a target more than ``MAX_Z`` SDs from its row's mean is refused
(EditError); more than ``WARN_Z`` is fitted with a ``UserWarning``.
"""
from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from .edits import EYE_SCALES, LID_LANDMARKS, MAX_LID_DEG
from .errors import EditError
from .symmetry import side_of, twin_name

MAX_Z = 6.0       # targets beyond mean ± 6 SD are refused
WARN_Z = 3.0      # targets beyond mean ± 3 SD are fitted with a warning
TARGET_WEIGHT = 1e4   # W: requested rows against held rows (z units)
HOLD_WEIGHT = 1.0     # μ
MOVE_WEIGHT = 1e-5    # λ, per mm²
EYE_SIZE_WEIGHT = 1e3   # per mm² of an eye's radius: its size changes last (the lids and
                        # the canthi first). At λ the first step of an inconsistent sheet
                        # doubled the eyes and turned ex 45° in, then folded: 2 SD sheets
                        # (30, 3dfn-european-female) MAE 0.44 mm; 1e2: 0.28; 1e3: 0.20; 1e4: 0.25
SMOOTH_WEIGHT = 1e-3  # σ, per mm² of difference between neighbouring landmarks' moves
GROUP_WEIGHT = 1e-2   # per mm² of a landmark's move apart from its segment group's mean:
                      # whole groups move, so the deformer's coarse layer carries them (30
                      # ANSUR II women: MAE 7.0 -> 3.9 mm; 3e-3: 4.3, 3e-2: 4.1). Measured
                      # landmarks too (freed, 18 mm); the face sheets pay at 4 SD (MAE 3.2 ->
                      # 4.6 mm) until the term was kept to groups a request reaches beyond
                      # (30 sheets of 3dfn-european-female at 4 SD: 4.64 -> 3.21 mm; 2 SD:
                      # 0.213 -> 0.202 mm; the ANSUR II women unchanged)
ITERATIONS = 8
STIFFENINGS, STIFFEN = 4, 30.0   # a step with no fold-free part: up to 4 times, × 30 the
                                 # move weight of the landmarks it folds near
TOLERANCE_SD = 1e-3   # stop when every requested row is within this many SDs (0.003-0.006 mm)
STALL = 1e-6          # ... or when a step lowers the cost by less than this share of it
FRACTION_HALVINGS = 3   # a step that folds: its longest fold-free fraction, to 1/8
MIN_DAMPING, MAX_DAMPING = 1e-4, 1e4   # Levenberg–Marquardt damping (× diag of the normal
                                       # equations): first tried, given up beyond
REACHED = 0.05        # set_measurement: reached within this (the row's unit)
RESIDUAL_COLUMNS = ("parameter", "set", "target", "value", "residual", "residual_sd")


def jacobian(rep, P: np.ndarray, mesh=None) -> tuple[np.ndarray, np.ndarray]:
    """(values (n_rows,), J (n_rows, n_lm·3)) of the report rows of ``rep`` (a Reporter) at
    positions ``P`` (n_lm, 3) mm: d value / d position, per unit of the row (mm, deg, ratio)."""
    meas = rep.measurements(P, mesh)
    final = rep.finals(meas)
    grads = rep.gradients(P, mesh)
    J = np.zeros((rep.n_parameters, 3 * len(rep.landmark_names)))
    for r_i, gi in enumerate(rep.reported.tolist()):
        g_list = (rep.quotient_gradients(gi, meas, final, grads)[0] if gi in rep.quotients
                  else grads.get(gi, []))
        for li, g in g_list:
            J[r_i, 3 * li:3 * li + 3] += g
    return final[rep.reported], J


def rows_for(rep, name, set_name=None, *, symmetric: bool = False) -> list[int]:
    """Report row indices of parameter ``name`` (``set_name`` to choose among sets); with
    ``symmetric`` a bilateral row brings its twin. EditError naming an unknown parameter."""
    cols = rep.parameter_columns
    params, sets = np.asarray(cols["parameter"], object), np.asarray(cols["set"], object)
    hit = np.flatnonzero(params == name)
    if set_name is not None:
        hit = hit[sets[hit] == set_name]
    if not len(hit):
        where = f" in set {set_name!r}" if set_name is not None else ""
        raise EditError(f"unknown parameter {name!r}{where}; the report's parameters are "
                        f"{', '.join(dict.fromkeys(params.tolist()))}")
    if len(hit) > 1:
        raise EditError(f"parameter {name!r} is in several sets ({', '.join(sets[hit])}); "
                        "give set=")
    out = [int(hit[0])]
    if symmetric and side_of(str(name)):
        twin = np.flatnonzero((params == twin_name(str(name))) & (sets == sets[hit[0]]))
        out += [int(i) for i in twin]
    return out


def population(rep) -> tuple[np.ndarray, np.ndarray]:
    """(mean, sd) arrays (n_rows,) of the report rows of ``rep``, in their units."""
    j = rep.judge(np.zeros(rep.n_parameters))
    return j["mean"], j["sd"]


def check_targets(rep, targets: dict[int, float], what: str) -> None:
    """EditError for a non-finite target or one beyond mean ± MAX_Z·sd; UserWarning beyond
    WARN_Z."""
    params = rep.parameter_columns["parameter"]
    mean, sd = population(rep)
    far = []
    for r, v in targets.items():
        if not np.isfinite(v):
            raise EditError(f"{what}: the value for {params[r]!r} must be a finite number, "
                            f"not {v!r}")
        z = (v - mean[r]) / sd[r]
        if abs(z) > MAX_Z:
            raise EditError(f"{what}: {params[r]} = {v:g} is {z:+.1f} SD from the mean "
                            f"{mean[r]:g} (sd {sd[r]:g}); plausible values lie within mean "
                            f"± {MAX_Z:g} SD ({mean[r] - MAX_Z * sd[r]:g} … "
                            f"{mean[r] + MAX_Z * sd[r]:g}). Nothing was changed")
        if abs(z) > WARN_Z:
            far.append(f"{params[r]} ({z:+.1f} SD)")
    if far:
        warnings.warn(f"{what}: fitting requests more than {WARN_Z:g} SD from the mean: "
                      + ", ".join(far) + "; expect larger errors", UserWarning, stacklevel=5)


def solve(model, targets: dict[int, float], *, what: str):
    """The Edit (``move_landmarks`` from ``model.state``) taking report rows ``targets``
    ({row index: value}) to their values, the other rows held softly (module docstring)."""
    rep = model.reporter
    base = model.state
    names = model.landmark_names
    sd = population(rep)[1]
    t_idx = np.array(sorted(targets), dtype=np.intp)
    t_val = np.array([targets[i] for i in t_idx])
    held = np.setdiff1d(np.arange(rep.n_parameters), t_idx)
    w_t = np.sqrt(TARGET_WEIGHT) / sd[t_idx]
    w_o = np.sqrt(HOLD_WEIGHT) / sd[held]
    L0 = base.landmarks
    v0, J0 = jacobian(rep, L0, model.measurement_mesh(base))
    used = np.abs(J0).reshape(len(v0), len(names), 3).sum(axis=(0, 2)) > 0
    reps = _representatives(model, base, np.ones(len(names), bool))
    eyes = _eye_variables(model, base, used)
    D = _neighbour_differences(surface_distances(model.prototype))  # (n_edges, n_lm)
    q0 = _variables(base, reps, eyes, np.zeros(len(eyes.lids)))
    q = q0.copy()                              # (n_rep·3 + n_eye + n_lid,) the variables, mm
    prior = np.sqrt(np.concatenate([np.full(3 * len(reps), MOVE_WEIGHT),   # (n_var,)
                                    np.full(len(eyes.first), EYE_SIZE_WEIGHT),
                                    np.full(len(eyes.lids), MOVE_WEIGHT)]))
    T = _response(model, base, reps, eyes, q)  # (n_lm·3, n_var)
    GT = (D @ T.reshape(len(names), -1)).reshape(-1, len(q))   # (n_edges·3, n_var)
    requested = np.abs(J0[t_idx]).reshape(len(t_idx), len(names), 3).sum(axis=(0, 2)) > 0
    C, axes = _group_deviations(model, requested)               # (n_c, n_lm), (n_c, 3)
    CT = ((C @ T.reshape(len(names), -1)).reshape(len(C), 3, len(q)) * axes[:, :, None]
          ).reshape(-1, len(q))                                             # (n_c·3, n_var)

    def residual(x, v, q):
        """The objective's residual vector at landmarks ``x``, values ``v``, variables ``q``."""
        moved = (stiff[:, None] * (x - L0)).ravel()
        return np.concatenate([w_t * (v[t_idx] - t_val), w_o * (v[held] - v0[held]),
                               np.sqrt(MOVE_WEIGHT) * moved, prior * (q - q0),
                               np.sqrt(SMOOTH_WEIGHT) * (D @ (x - L0)).ravel(),
                               np.sqrt(GROUP_WEIGHT) * (axes * (C @ (x - L0))).ravel()])

    def evaluate(dq):
        """(edit, x, q, v, cost) of the step ``dq`` from ``q``; None when an edit
        refuses it."""
        try:
            trial = model.edit_for(_operation(model, base, reps, eyes, q + dq))
        except EditError:           # a step past what an edit allows
            return None
        x_t = trial.state.landmarks
        q_t = _variables(trial.state, reps, eyes, _lid_arcs(trial.operation, eyes))
        v_t = rep.finals(rep.measurements(x_t, model.measurement_mesh(trial.state)))[
            rep.reported]
        r_t = residual(x_t, v_t, q_t)
        return trial, x_t, q_t, v_t, float(r_t @ r_t)

    def fold_free_part(dq):
        """The longest fold-free fraction of step ``dq`` (which folds) found by ``FRACTION_HALVINGS`` bisections, if it lowers the cost; else None."""
        best, lo, hi = None, 0.0, 1.0
        for _ in range(FRACTION_HALVINGS):
            t = 0.5 * (lo + hi)
            part = evaluate(t * dq)
            if part is not None and model.breach(part[0]) is None:
                lo = t
                best = part if part[-1] < cost else best
            else:
                hi = t
        return best

    stiff = np.ones(len(names))    # per landmark, × the move weight: raised where steps fold
    index = {n: i for i, n in enumerate(names)}
    x, state, edit, v, J = L0, base, None, v0, J0
    cost, damping, stiffened = float(residual(x, v, q) @ residual(x, v, q)), 0.0, 0
    if _spans_groups(model, requested):   # first the whole figure, stretched about the floor
        goal = v0.copy()
        goal[t_idx] = t_val
        trial = evaluate(_stretch_step(J0, v0, goal, sd, L0, reps, len(q)))
        if trial is not None and trial[-1] < cost and model.breach(trial[0]) is None:
            edit, x, q, v, cost = trial
            state = edit.state
            J = jacobian(rep, x, model.measurement_mesh(state))[1]
    for _ in range(ITERATIONS):
        if edit is not None and np.all(np.abs(v[t_idx] - t_val) / sd[t_idx] < TOLERANCE_SD):
            break
        Jv = J @ T
        A = np.vstack([w_t[:, None] * Jv[t_idx], w_o[:, None] * Jv[held],
                       np.sqrt(MOVE_WEIGHT) * np.repeat(stiff, 3)[:, None] * T,
                       np.diag(prior), np.sqrt(SMOOTH_WEIGHT) * GT,
                       np.sqrt(GROUP_WEIGHT) * CT])
        H, g = A.T @ A, -A.T @ residual(x, v, q)        # normal equations
        breach = None
        while True:     # Levenberg–Marquardt: damp a step that does not lower the cost
            dq = np.linalg.solve(H + damping * np.diag(np.diag(H)), g)
            trial = evaluate(dq)
            if trial is not None and trial[-1] < cost:
                breach = model.breach(trial[0])
                if breach is not None:      # folds: its fold-free part
                    trial = fold_free_part(dq)
                break
            if damping > MAX_DAMPING:
                trial = None
                break
            damping = max(10.0 * damping, MIN_DAMPING)
        if breach is not None and stiffened < STIFFENINGS:
            # the step folds: move the landmarks it folds near less from now on
            stiff[[index[n] for n in model.moves_with(breach.near, base)]] *= STIFFEN
            stiffened += 1
            if trial is None:       # no fold-free part of it: solve again
                cost = float(residual(x, v, q) @ residual(x, v, q))
                continue
        if trial is None:
            break
        edit, x, q, v, cost_t = trial
        improved = cost - cost_t
        state = edit.state
        J = jacobian(rep, x, model.measurement_mesh(state))[1]
        cost, damping = float(residual(x, v, q) @ residual(x, v, q)), damping / 10.0
        if improved < STALL * cost_t:
            break
    if edit is None:    # no step lowers the cost fold-free: the shape as it is
        edit = model.edit_for(_operation(model, base, reps, eyes, q0))
    return edit


PROBE_MM = 1e-3   # finite-difference step of the edit's response, mm
EYE_RADIUS_MM = 12.0   # an eye scale's variable is the eye's radius change, about mm
NEIGHBOURS = 6         # each landmark's nearest landmarks whose moves are kept alike
STRAIN_MM = 10.0       # neighbours this far apart weigh 1 in the smoothness term


def _spans_groups(model, requested: np.ndarray) -> bool:
    """Whether the landmarks ``requested`` (n_lm,) bool reach beyond every one of the
    deformer's segment groups (a body sheet; a face sheet lies within the head)."""
    return all((requested & ~np.isin(np.arange(len(requested)), m)).any()
               for m in model.deformer.segments.members)


def _stretch_step(J, v, goal, sd, L, reps, n_var) -> np.ndarray:
    """(n_var,) the variables' change that stretches the figure vertically about the floor
    (y = 0) by the factor whose linearised values best meet ``goal`` (n_rows,): the
    requested rows' targets, the other rows' values (each row by its SD ``sd``; ``J``
    (n_rows, n_lm·3) and ``v`` (n_rows,) at landmarks ``L`` (n_lm, 3) mm). A tall woman's
    heights need the whole body longer, which steps cut at their first fold reached only in
    part; one height asked alone stretches the figure little, the rows it holds pulling back."""
    vertical = np.zeros_like(L)
    vertical[:, 1] = L[:, 1]
    u = (J @ vertical.ravel()) / sd                  # d z / d stretch, per row
    stretch = -float(u @ ((v - goal) / sd)) / max(float(u @ u), 1e-12)
    dq = np.zeros(n_var)
    dq[:3 * len(reps)] = (stretch * vertical[reps]).ravel()
    return dq


def _group_deviations(model, requested: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(C, axes)``: C (n_c, n_lm) rows e_i − mean_k for each landmark i of each of the
    deformer's segment groups k (``Deformer.segments``) that the request reaches beyond
    (some landmark of ``requested`` (n_lm,) bool, those the requested rows measure, is not
    in it), and axes (n_c, 3) which axes count (x not in a group with both sides: a
    symmetric widening is no group motion). A request within one group (a face sheet: the
    head) changes that group's shape, not its place."""
    seg = model.deformer.segments
    names = model.landmark_names
    rows, axes = [], []
    for members in seg.members:
        inside = np.zeros(len(names), bool)
        inside[members] = True
        if not (requested & ~inside).any():
            continue
        sides = {side_of(names[i]) for i in members}
        for i in members:
            row = np.zeros(len(names))
            row[members] -= 1.0 / len(members)
            row[i] += 1.0
            rows.append(row)
            axes.append([0.0 if {"l", "r"} <= sides else 1.0, 1.0, 1.0])
    return np.array(rows).reshape(-1, len(names)), np.array(axes, float).reshape(-1, 3)


def _neighbour_differences(d: np.ndarray) -> np.ndarray:
    """(n_edges, n_lm) rows (e_i − e_j)·STRAIN_MM / d_ij for each landmark ``i`` and its
    ``NEIGHBOURS`` nearest landmarks ``j`` by ``d`` (n_lm, n_lm) mm: the moves of near
    landmarks are kept alike, the nearer the more (a difference per mm apart: a strain)."""
    d = d.copy()
    np.fill_diagonal(d, np.inf)
    near = np.argsort(d, axis=1)[:, :NEIGHBOURS]
    edges = {tuple(sorted((i, int(j)))) for i in range(len(d)) for j in near[i]
             if np.isfinite(d[i, j])}
    D = np.zeros((len(edges), len(d)))
    for k, (i, j) in enumerate(sorted(edges)):
        w = STRAIN_MM / max(d[i, j], 1e-6)
        D[k, i], D[k, j] = w, -w
    return D


@functools.lru_cache(maxsize=4)
def surface_distances(prototype) -> np.ndarray:
    """(n_lm, n_lm) mm: distances between the landmarks along the edges of ``prototype``'s
    body mesh at rest (each landmark at its vertex, ``prototype.landmarks["vertex"]``).
    Along the surface, not through the air: in the A pose the elbow is a hand's breadth
    from the waist, and neighbours by straight distance tied radiale to iliocristale and
    thelion. Once per prototype (Dijkstra, ~0.4 s)."""
    V = prototype.vertices[prototype.groups["body"]]
    F = prototype.body_faces
    e = np.vstack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    graph = coo_matrix((np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1), (e[:, 0], e[:, 1])),
                       shape=(len(V), len(V))).tocsr()
    at = prototype.landmarks["vertex"].to_numpy()
    return dijkstra(graph, directed=False, indices=at)[:, at]


@dataclass(frozen=True)
class _EyeVariables:
    """The eye variables of a solve: ``first`` (n_eye,) the eye scale each size variable
    reads (0 left, 1 right), ``sides`` the eyes each sets; ``lids`` the lid landmarks
    (``LID_LANDMARKS``) whose opening each lid variable sets (mm of arc on a sphere of
    ``EYE_RADIUS_MM``: the lid's travel over the eye), their twins mirroring them."""

    first: np.ndarray
    sides: list
    lids: list


def _eye_variables(model, state, used: np.ndarray) -> _EyeVariables:
    """The eye sizes (one for both eyes when they mirror) unless the report uses no eye
    landmark that only follows its ``en`` (their distances change with the size), and a
    lid opening for each lid landmark the report uses (one per mirrored pair): ps–pi
    cannot change while the lids ride the eye unmoved, and moved freely they folded."""
    names = model.landmark_names
    eye_rows = [n for i, n in enumerate(names) if used[i] and n[:-2] in EYE_FOLLOWERS]
    mirrored = state.symmetric and "eye" not in state.asymmetric
    lids = sorted({n[:-1] + "l" if mirrored else n for n in eye_rows if n[:-2] in LID_LANDMARKS})
    if not eye_rows:
        return _EyeVariables(np.zeros(0, np.intp), [], lids)
    if mirrored:
        return _EyeVariables(np.array([0], np.intp), [[0, 1]], lids)
    return _EyeVariables(np.array([0, 1], np.intp), [[0], [1]], lids)


EYE_FOLLOWERS = ("ex", "ps", "pi", "crease")   # on the eye sphere, following their en


def _variables(state, reps, eyes: _EyeVariables, lids: np.ndarray) -> np.ndarray:
    """(n_rep·3 + n_eye + n_lid,) the variables of ``state``: the positions of landmarks
    ``reps``, the eyes' radii, and the lid openings ``lids`` (n_lid,) mm of arc (not a
    State's: each edit's own, from its base)."""
    return np.concatenate([state.landmarks[reps].ravel(),
                           EYE_RADIUS_MM * state.eye_scale[eyes.first], lids])


def _lid_arcs(operation: dict, eyes: _EyeVariables) -> np.ndarray:
    """(n_lid,) the lid openings of ``eyes.lids``, mm of arc, in a ``move_landmarks``
    record of ``_operation``."""
    return np.radians([operation["lids"][n] for n in eyes.lids]) * EYE_RADIUS_MM


def _operation(model, state, reps, eyes: _EyeVariables, q) -> dict:
    """The ``move_landmarks`` record for variables ``q`` (n_rep·3 + n_eye + n_lid,)."""
    names = model.landmark_names
    P = q[:3 * len(reps)].reshape(-1, 3)
    op = {"op": "move_landmarks", "targets": {names[i]: p.tolist() for i, p in zip(reps, P)}}
    n_eye = len(eyes.first)
    if n_eye:
        es = state.eye_scale.astype(float).copy()
        for value, sides in zip(q[3 * len(reps):][:n_eye] / EYE_RADIUS_MM, eyes.sides):
            es[sides] = np.clip(value, *EYE_SCALES)
        op["eye_scale"] = es.tolist()
    if eyes.lids:
        arcs = q[3 * len(reps) + n_eye:]
        op["lids"] = {n: float(np.clip(np.degrees(a / EYE_RADIUS_MM), -MAX_LID_DEG,
                                       MAX_LID_DEG)) for n, a in zip(eyes.lids, arcs)}
    return op


def _representatives(model, state, used: np.ndarray) -> np.ndarray:
    """Indices of the landmarks of ``used`` (bool (n_lm,)) the solve moves: one per
    ``moves_with`` group (coincident landmarks, mirrored twins when symmetric follow it),
    leaving out followers (the eye landmarks of an ``en``: they move with the eye, whose
    size is ``scale_eye``'s; moved on their own along the eyeball they fold the lids)."""
    names = model.landmark_names
    moved = {n: model.moves_with(n, state) for n in names}
    groups = {i: frozenset(moved[names[i]]) for i in np.flatnonzero(used)}
    followers = {m for i, g in groups.items() for m in g if names[i] not in moved[m]}
    seen, out = set(), []
    for i, g in groups.items():
        if g not in seen and names[i] not in followers:
            seen.add(g)
            out.append(i)
    return np.array(out, dtype=np.intp)


def _response(model, state, reps: np.ndarray, eyes, q: np.ndarray) -> np.ndarray:
    """(n_lm·3, n_var) d landmarks / d variables ``q`` (the positions of landmarks ``reps``,
    then the eye radii) of the edit from ``state``, by ``PROBE_MM`` probes of
    ``model.edit_for`` (what follows a landmark follows: coincident ones, an ``en``'s eye,
    the mirrored twin, the eye sphere, the planes, the volumes). A landmark's group moves
    only its own members, so one probe per axis moves every group at once; a group holding
    a sculpt sphere's anchor (``en``: the eye and its lids follow it) is probed alone."""
    names = model.landmark_names
    index = {n: i for i, n in enumerate(names)}
    anchors = {sp.anchor for sp in model.deformer.spheres if sp.anchor is not None}
    members = [[index[m] for m in model.moves_with(names[i], state)] for i in reps]
    alone = [k for k, g in enumerate(members) if anchors & {names[m] for m in g}]
    together = [k for k in range(len(reps)) if k not in alone]

    def moved_by(dq):
        return (model.edit_for(_operation(model, state, reps, eyes, q + dq), state)
                .state.landmarks - L) / PROBE_MM
    L = model.edit_for(_operation(model, state, reps, eyes, q), state).state.landmarks
    T = np.zeros((len(names), 3, len(q)))
    for a in range(3):
        dq = np.zeros(len(q))
        dq[3 * np.array(together, dtype=np.intp) + a] = PROBE_MM
        d = moved_by(dq)
        for k in together:
            T[members[k], :, 3 * k + a] = d[members[k]]
        for k in alone:
            dq = np.zeros(len(q))
            dq[3 * k + a] = PROBE_MM
            T[:, :, 3 * k + a] = moved_by(dq)
    for v in range(3 * len(reps), len(q)):
        dq = np.zeros(len(q))
        dq[v] = PROBE_MM
        T[:, :, v] = moved_by(dq)
    return T.reshape(3 * len(names), len(q))


def free_floor(model, targets: dict[int, float]) -> np.ndarray:
    """(n_t,) residuals (the rows' units) of rows ``targets`` ({row index: value}, in
    sorted row order) at the best SD-weighted least-squares fit by landmarks free of every
    rule but symmetry: no mesh, eye sphere or volume, midline landmarks kept at their x,
    twins mirrored when the model is symmetric (tangential rows on the current mesh). No
    fit of the model can come closer: the error an inconsistent sheet imposes (sn–sts
    longer than sn–ls + ls–sts). Gauss–Newton from the current landmarks
    (``scipy.optimize.least_squares``)."""
    from scipy.optimize import least_squares
    rep, state = model.reporter, model.state
    names = list(model.landmark_names)
    index = {n: i for i, n in enumerate(names)}
    columns = []            # the free coordinates: (n_lm·3,) each, what one unit moves
    for i, n in enumerate(names):
        side = side_of(n) if state.symmetric else "free"
        if side == "r":
            continue        # mirrors its left twin
        for axis in range(3) if side is not None else (1, 2):
            col = np.zeros(3 * len(names))
            col[3 * i + axis] = 1.0
            if side == "l":
                col[3 * index[twin_name(n)] + axis] = -1.0 if axis == 0 else 1.0
            columns.append(col)
    R = np.array(columns).T                                  # (n_lm·3, n_free)
    L0 = state.landmarks.ravel()
    mesh = model.measurement_mesh(state)
    rows = np.array(sorted(targets), dtype=np.intp)
    goal = np.array([targets[i] for i in rows])
    w = 1.0 / population(rep)[1][rows]

    def at(u):
        return jacobian(rep, (L0 + R @ u).reshape(-1, 3), mesh)

    fit = least_squares(lambda u: w * (at(u)[0][rows] - goal), np.zeros(R.shape[1]),
                        jac=lambda u: (w[:, None] * at(u)[1][rows]) @ R)
    return at(fit.x)[0][rows] - goal


def residuals(model, targets: dict[int, float]) -> pd.DataFrame:
    """Requested vs achieved per requested row (columns RESIDUAL_COLUMNS; residual in the
    row's unit, residual_sd in SDs)."""
    rep = model.reporter
    rows = sorted(targets)
    cols = rep.parameter_columns
    r = model.report()
    value = r["value"].to_numpy()[rows]
    target = np.array([targets[i] for i in rows])
    return pd.DataFrame({"parameter": [cols["parameter"][i] for i in rows],
                         "set": [cols["set"][i] for i in rows], "target": target,
                         "value": value, "residual": value - target,
                         "residual_sd": (value - target) / r["sd"].to_numpy()[rows]})


def read_sheet(rep, sheet, *, symmetric: bool = False) -> dict[int, float]:
    """{report row: value} of a measurement sheet: a {parameter: value} dict, a DataFrame
    with columns ``parameter``, ``value`` (optional ``set``) or a CSV path with them.
    EditError naming the row and column of a bad entry."""
    where = "fit_measurements"
    if isinstance(sheet, (str, Path)):
        where = str(sheet)
        try:
            sheet = pd.read_csv(sheet, dtype={"parameter": str, "set": str})
        except (OSError, ValueError, pd.errors.ParserError) as exc:
            raise EditError(f"{where}: cannot read the measurement sheet ({exc})") from None
    if isinstance(sheet, dict):
        sheet = pd.DataFrame({"parameter": list(sheet), "value": list(sheet.values())})
    if not isinstance(sheet, pd.DataFrame):
        raise EditError(f"{where}: give a {{parameter: value}} dict, a DataFrame or a CSV "
                        f"path, not {sheet!r:.60}")
    missing = {"parameter", "value"} - set(sheet.columns)
    if missing:
        raise EditError(f"{where}: the sheet needs the columns parameter, value (missing "
                        f"{', '.join(sorted(missing))})")
    if sheet.empty:
        raise EditError(f"{where}: the measurement sheet is empty")
    out: dict[int, float] = {}
    given: set[int] = set()
    has_set = "set" in sheet.columns
    for line, (_, row) in enumerate(sheet.iterrows(), start=1):
        name = row["parameter"]
        set_name = row["set"] if has_set and isinstance(row["set"], str) else None
        try:
            idx = rows_for(rep, name, set_name, symmetric=symmetric)
        except EditError as exc:
            raise EditError(f"{where}: row {line}, column 'parameter': {exc}") from None
        v = row["value"]
        try:
            v = float(v) if not isinstance(v, (bool, np.bool_, str, bytes)) else None
        except (TypeError, ValueError):
            v = None
        if v is None or not np.isfinite(v):
            raise EditError(f"{where}: row {line}, column 'value': {row['value']!r} is not a "
                            f"finite number (parameter {name!r})")
        if idx[0] in given:
            raise EditError(f"{where}: row {line}, column 'parameter': {name!r} is given "
                            "twice")
        given.add(idx[0])
        out[idx[0]] = v
        for i in idx[1:]:           # a twin (symmetry) unless the sheet gives it itself
            if i not in given:
                out[i] = v
    return out


def number(value, what: str) -> float:
    """``value`` as a finite float; EditError naming ``what`` otherwise."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise EditError(f"{what}: the value must be a number, not {value!r:.40}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise EditError(f"{what}: the value must be a number, not {value!r:.40}") from None
    if not np.isfinite(v):
        raise EditError(f"{what}: the value must be finite, not {value!r:.40}")
    return v


def caricature_targets(rep, report: pd.DataFrame, factor, parameters=None,
                       set_name=None) -> dict[int, float]:
    """{report row: mean + factor·(value − mean)} for the rows named in ``parameters``
    (default all) of set ``set_name`` (default all sets)."""
    f = number(factor, "caricature")
    if parameters is None:
        rows = np.flatnonzero(report["set"].to_numpy() == set_name) if set_name is not None \
            else np.arange(len(report))
        if not len(rows):
            raise EditError(f"caricature: no report rows in set {set_name!r}")
        rows = rows.tolist()
    else:
        if isinstance(parameters, str):
            parameters = [parameters]
        rows = [i for p in parameters for i in rows_for(rep, p, set_name)]
    value, mean = report["value"].to_numpy(), report["mean"].to_numpy()
    return {int(i): float(mean[i] + f * (value[i] - mean[i])) for i in rows}


def warn_unreached(result: pd.DataFrame, what: str) -> None:
    """UserWarning naming the rows of a residual table not within ``REACHED`` of target."""
    far = result[result["residual"].abs() > REACHED]
    if len(far):
        warnings.warn(f"{what}: " + "; ".join(
            f"{r.parameter} reached {r.value:.3f} instead of {r.target:.3f}"
            for r in far.itertuples()) + " (held by the landmark rules: the planes, "
            "the limb volumes, the eye sizes' range; or every step further folds the mesh)", UserWarning, stacklevel=4)
