"""``simulate-accordion``: fold a curved accordion and measure its equilibrium shape.

Contract: shared/CONVENTIONS.md (flags, JSON keys, exit codes 0/2/3, ``error:`` lines).
"""

from __future__ import annotations

import argparse
import logging

import numpy as np

from accordion.cli import (
    AnalysisError,
    CommandError,
    InputError,
    add_pattern_args,
    make_parser,
    positive_float,
    positive_int,
    run,
)
from accordion.pattern import Pattern

from .mesh import MeshTooLarge, check_holes

__all__ = ["main"]

log = logging.getLogger("creaselab.sim")
NMM_TO_J = 1e-3
#: --seeds: R of the equilibria reached with other imperfection seeds differing by more than
#: this (relative to the reported one) is warned about.  Measured 2026-12-14 (sixteenth
#: session): N=13 l=60 w=14.3 medium, seeds 0-4, 96.39-96.63 mm with the mirror check and
#: 96.94-97.52 mm in the strict half model (three equilibria); N=7 l=30 w=14.3 h = w/2.2: 59.37
#: mm (four seeds) or 63.78 mm (one), 7.4% apart.
PATH_RTOL = 0.01
#: two converged seeds reached the same equilibrium when their total energies agree to this
#: (relative) and their R to PATH_SAME_R
PATH_SAME_E = 1e-7
PATH_SAME_R = 1e-5


def _parser() -> argparse.ArgumentParser:
    p = make_parser("simulate-accordion", "Fold a curved accordion (elastic shell model) and measure R, "
                    "Psi_edge, twist and the deformation regime of the equilibrium.")
    add_pattern_args(p, required=True)
    p.add_argument("--E-GPa", type=positive_float, default=4.0, help="Young modulus, GPa (4)")
    p.add_argument("--nu", type=float, default=0.4, help="Poisson ratio (0.4)")
    p.add_argument("--psi0-deg", type=positive_float, default=90.0,
                   help="rest angle of the creases, deg (90)")
    p.add_argument("--S0-mm", type=positive_float, default=None, help="crease half-width, mm (3 t)")
    p.add_argument("--k-N", type=positive_float, default=None,
                   help="crease stiffness per unit length, N (default B / (2 S0))")
    p.add_argument("--resolution", choices=["auto", "coarse", "medium", "fine"], default="auto",
                   help="mesh: coarse (one N5B8-like cell per face), medium, fine (graded shell); auto")
    p.add_argument("--h-mm", type=positive_float, default=None,
                   help="element size, mm (overrides --resolution)")
    p.add_argument("--model", choices=["auto", "half", "full"], default="auto",
                   help="half model (odd N only, mirror at crease (N+1)/2) or full; auto: half for odd N "
                   "except on the coarse mesh, checked against the full model after every stage and "
                   "continued in the full model where the symmetric state is a saddle of the whole sheet; "
                   "half: the half model without that check")
    p.add_argument("--steps", type=positive_int, default=5,
                   help="folding increments per crease family (5: 20%%)")
    p.add_argument("--max-iter", type=positive_int, default=500, help="Newton iterations per stage (500)")
    p.add_argument("--timeout", type=positive_float, default=None,
                   help="wall-clock limit of the folding, s; with --out the finished stages are kept "
                   "there and the same command run again resumes from them")
    p.add_argument("--seed", type=int, default=0, help="seed of the out-of-plane imperfection")
    p.add_argument("--seeds", type=positive_int, default=1,
                   help="fold with K imperfection seeds (--seed, --seed + 1, ...) and report the equilibrium of "
                   "lowest energy, with R of every one in the JSON's 'paths' and a warning when they differ by "
                   f"more than {100 * PATH_RTOL:g}%%: the sheet has several equilibria and which one the folding "
                   "reaches can depend on the imperfection (1: one folding). Needs one mesh for every seed "
                   "(--resolution coarse/medium/fine or --h-mm); --timeout applies to each folding")
    p.add_argument("--holes", action="store_true",
                   help="holes of radius r = sqrt(2) S0 at the vertices (as in the paper; needs 4 r <= w); the "
                   "elements at the creases become at most r/3 (medium, fine, --h-mm), and --resolution auto "
                   "refines them to r/3, r/6, r/12, each level started from the one before. Without holes R "
                   "keeps moving with that element size.")
    p.add_argument("--crease-band", action="store_true",
                   help="model every crease as the paper's FEM does: a band of the sheet 2 S0 wide whose rest "
                   "curvature (pi - Psi0) / (2 S0) folds it, instead of a line hinge of stiffness B / (2 S0); "
                   "needs --holes (whose mesh resolves the bands), not --k-N. Folds from flat.")
    p.add_argument("--thermal-creases", action="store_true",
                   help="fold the creases as the paper's FEM does, by heating one side: their mid-surface "
                   "also stretches along the crease, by (pi - Psi0) t / (2 A S0) with A = 2.8 (+ mountain, "
                   "- valley; 9.35%% at 90 deg), carried by bars of stiffness E t 2 S0 (sim/crease_bars.py)")
    p.add_argument("--linear-solver", choices=["auto", "pardiso", "qdldl", "cholmod"], default="auto",
                   help="Newton's sparse solver: pardiso (MKL PARDISO's supernodal LDL^T, 3.0-6.6x faster per "
                   "factorisation than qdldl on 4k-34k DOFs; installed with creaselab on x86-64), qdldl "
                   "(simplicial LDL^T, BSD, every platform) or cholmod (supernodal Cholesky; needs cvxopt, "
                   "which is GPL-3: pip install cvxopt); auto (the default): pardiso where it imports and the "
                   "model has at least 500 free DOFs, else qdldl. Results agree to rounding, which can change "
                   "the equilibrium reached where the sheet has several; the JSON's params.linear_solver "
                   "names the one that ran")
    return p


def _simulate_kw(args, pattern, half) -> dict:
    """Keyword arguments of sim.simulate.simulate shared by every resolution."""
    from .crease_bars import thermal_crease_strain

    eps = thermal_crease_strain(pattern.psi0, pattern.t, pattern.S0) if args.thermal_creases else 0.0
    return {"half": half, "k": args.k_N, "n_steps": args.steps, "mirror_check": args.model == "auto",
            "max_iter": args.max_iter, "seed": args.seed, "holes": args.holes, "crease_strain": eps,
            "linear_solver": args.linear_solver, "checkpoint": getattr(args, "checkpoint", None),
            "crease_band": bool(getattr(args, "crease_band", False))}


#: names of the stage checkpoints simulate-accordion keeps in --out DIR while it works
#: (sim.simulate's ``checkpoint-<key>.npz``), removed once the results are written
CHECKPOINT_PREFIX = "checkpoint-"


def _checkpoint(out):
    """Stage checkpoints in the --out folder (None without one): every simulation of the
    command saves its finished stages there, and the same command run again resumes from them
    (sim.checkpoint)."""
    if out.root is None:
        return None
    from .checkpoint import Checkpoint

    def save(name: str, data: bytes) -> None:
        out.write_bytes(name, data)

    return Checkpoint(out.read_owned, save)


# --resolution auto: successive shell meshes (largest element h as a fraction of w, or a
# named resolution); the coarsest whose R agrees with the next finer one within AUTO_RTOL is
# kept.  The coarse N5B8-like mesh is not a candidate: it cannot facet and its R is far off
# (benchmarks/results/sim_speed_accuracy.csv).
AUTO_LEVELS = (("h=w/1.5", None, 1 / 1.5), ("h=w/2.2", None, 1 / 2.2), ("medium", "medium", None),
               ("fine", "fine", None))
AUTO_RTOL = 0.01
#: with --holes: the element size at the creases halved from a third of the hole radius, the
#: largest kept at medium's w/3 (the faces are refined after, AUTO_FACE_DIVS).  The holes' mesh
#: always resolves the hole (h_min <= r/3), so the levels above would call R converged without
#: refining the creases, where it does move: N=3 l=12 w=10 t=0.3, h_min =
#: r/3, r/4.5, r/6, r/9: R = 63.63, 64.16, 65.67, 65.70 mm (benchmarks/results/
#: sim_convergence_t0.3.csv; steps of 1.5 are too small to see the jump at r/6).
AUTO_HOLE_LEVELS = (3.0, 6.0, 12.0)
#: with --holes, after the creases: the faces' largest element w/3 -> w/d at the creases' element
#: size reached, each level started from the one before.  Refining only h_min misses
#: where R moves most: on N=3 l=12 w=10 (holes, growth 0.3) R falls from h_max = w/3 to w/12,
#: w/24, w/36 by 6.1, 11.3, 10.8% at t = 0.3 (h_min = r/6; 0.6% between the last two) and by
#: 4.5, 9.0, 12.2% at t = 0.1 (h_min = r/3; still 3.5% between the last two): the faces'
#: ridges want elements of a few tenths of a mm (2026-12-14, benchmarks/sim_convergence.py
#: --faces; the "halving h_max moves R by 0.4%" measured before halved a size the grading
#: never reached).
AUTO_FACE_DIVS = (12.0, 24.0, 36.0)
#: a face or cross level of more DOFs (3 per node in the mesh) is not run (the refinement ends
#: there, with a warning): the paper's N=13 l=60 w=14.3 half model at r/3 has 24k DOFs, 53k at
#: h_max = w/12, 130k at w/24 (3.1 GB peak, 98-106 s from the w/12 state), 254k at w/36
#: (measured 2026-12-14, docs/sim.md "Known limits")
AUTO_FACE_MAX_DOFS = 150000


def _holes_start(pattern, args, half, timeout):
    """With --holes: medium without holes, the state the holes mesh starts from (mesh
    sequencing, sim.transfer; a strict half model where the half is used: only a start, whose
    symmetric path the holes mesh checks itself), or None when it does not converge.
    N=13 l=60 w=14.3 at h_min = r/3 (medium's holes mesh): 24.9 + 208.9 s and 227 Newton
    iterations against 580 and 605 s from flat, R = 141.53 against 140.69 mm (a neighbouring
    equilibrium, 1% higher in energy); N=5 l=20 w=10: 78 against 317 iterations, R = 75.76
    against 77.13 mm; N=3 l=12 w=10 t=0.3: the protocol's equilibrium (docs/sim.md, "Mesh
    sequencing")."""
    from .simulate import simulate

    if args.crease_band:  # the bands need the holes' elements: no line-hinge start
        return None
    kw = {**_simulate_kw(args, pattern, half), "holes": False, "mirror_check": False}
    pre = simulate(pattern, "medium", timeout=timeout, **kw)
    if pre.success:
        return pre
    log.info("medium without holes did not converge (%s); the holes mesh folds from flat", pre.message)
    return None


def _auto(pattern, args, half):
    """Refine until R converges to AUTO_RTOL; returns (SimResult, label, reason, h_mm, warning),
    the warning None unless R did not converge."""
    import time

    from .observables import measure_R
    from .simulate import simulate

    t0 = time.perf_counter()
    chain = []
    prev = None
    stopped = None  # why the refinement ended before R converged, when it did not run out of levels
    levels = [(label, resolution, None if h_rel is None else h_rel * pattern.w, None)
              for label, resolution, h_rel in AUTO_LEVELS]
    first = None  # with holes: the start of the first level, medium without holes
    if args.holes:
        r_hole = pattern.hole_radius
        levels = [(f"h_min=r/{d:g}", "medium", pattern.w / 3.0, (r_hole / d, pattern.w / 3.0))
                  for d in AUTO_HOLE_LEVELS]
        first = _holes_start(pattern, args, half, args.timeout)
        if first is not None:
            chain.append(f"start: medium without holes, R = {measure_R(first)[0].R:.4g} mm "
                         f"({first.model.n_dofs} DOFs)")
            log.info("auto: %s", chain[-1])
    sizes_of = {label: sizes[0] for label, _, _, sizes in levels if sizes}  # the creases' h_min per level
    for label, resolution, h_mm, sizes in levels:
        left = None if args.timeout is None else max(args.timeout - (time.perf_counter() - t0), 0.0)
        if left is not None and left <= 0 and prev is not None:  # (the first level reports its timeout)
            stopped = f"the --timeout of {args.timeout:g} s was spent before {label}"
            break
        # with holes each level after the first starts from the one before (mesh sequencing,
        # sim.transfer): N=3 l=12 w=10 t=0.3 at r/6: 6 Newton iterations instead of 152, the
        # same equilibrium; without holes R moves by 5-20% between the levels and the levels
        # keep the protocol (their states would differ from those of the sweeps and benchmarks)
        start = (prev[0] if prev is not None else first) if args.holes else None
        res = simulate(pattern, resolution or "medium", h_mm=None if sizes else h_mm, sizes=sizes, timeout=left,
                       start=start, **_simulate_kw(args, pattern, half))
        if not res.success:
            if prev is None:
                return res, label, f"auto: {label} did not converge", h_mm, None
            stopped = (f"{label} stopped at the --timeout of {args.timeout:g} s" if "timeout" in res.message
                       else f"{label} did not converge ({res.message})")
            break
        R = measure_R(res)[0].R
        came = "the level before" if prev is not None else "medium without holes"
        chain.append(f"{label}: R = {R:.4g} mm ({res.model.n_dofs} DOFs"
                     + (f", from {came}" if res.start and not res.start["fallback"] else "") + ")")
        log.info("auto: %s", chain[-1])
        if prev is not None and abs(R - prev[3]) <= AUTO_RTOL * abs(R):
            change = 100 * abs(R - prev[3]) / abs(R)
            faces = ""
            if args.holes:
                face, face_change = _face_check(pattern, args, half, prev, sizes_of[prev[1]], t0, chain)
                if face is not None:
                    return face
                faces = f", finer faces (h_max = w/{AUTO_FACE_DIVS[0]:g}) by {face_change:.2g}%"
            why = (f"auto: {prev[1]} is converged: the next finer mesh changes R by {change:.2g}%{faces} <= "
                   f"{100 * AUTO_RTOL:g}% ({'; '.join(chain)})")
            return prev[0], prev[1], why, prev[2], None
        last = prev
        prev = (res, label, h_mm, R)
    res, label, h_mm, R = prev
    why = (f"auto: R not converged to {100 * AUTO_RTOL:g}% within the meshes tried; reporting the finest "
           f"({'; '.join(chain)})" + (f"; {stopped}" if stopped else ""))
    warning = f"R is not converged under mesh refinement ({why[6:]})"
    n_levels = len(chain) - (first is not None)  # the start is not a level
    if n_levels > 1:
        hint = ("without --holes the line-hinge model's R keeps rising with refinement" if not args.holes
                else "with holes R settles once the creases' elements are a few times smaller than the hole; "
                "the faces' element size was not refined (that check runs once the creases' levels agree)")
        warning = (f"R is not converged under mesh refinement: the last refinement ({last[1]} -> {label}) "
                   f"changed it by {100 * abs(R - last[3]) / abs(R):.2g}%, more than {100 * AUTO_RTOL:g}% "
                   f"({'; '.join(chain)}); {hint} (docs/sim.md, 'Known limits')")
    if stopped and n_levels == 1:
        warning = (f"R's convergence under mesh refinement was not checked: {stopped}; reporting {label} "
                   f"({chain[-1]})")
    elif stopped:
        warning += f"; the refinement ended early: {stopped}"
    return res, label, why, h_mm, warning


def _extra_level(pattern, args, half, start, sizes, label, t0, chain):
    """One --holes refinement level beyond the creases' (:func:`_face_check`,
    :func:`_cross_check`): ``sizes`` = (h_min, h_max) mm, folded from the SimResult ``start``.

    Returns (SimResult, R mm, None) and appends the level's line to ``chain``, or (None, None,
    why it was not run or did not converge): more than AUTO_FACE_MAX_DOFS, a mesh too large,
    the --timeout spent or reached, no convergence."""
    import time

    from .mesh import MeshTooLarge, accordion_mesh
    from .observables import measure_R
    from .simulate import simulate

    half = start.model.is_half
    try:
        mesh = accordion_mesh(pattern, half=half, holes=True, sizes=sizes, band=args.crease_band)
        n_dofs = 3 * int(mesh.in_faces.sum())
        if n_dofs > AUTO_FACE_MAX_DOFS:
            return None, None, f"{label} would need ~{n_dofs} DOFs (more than {AUTO_FACE_MAX_DOFS})"
    except MeshTooLarge as exc:
        return None, None, f"{label}: {exc}"
    left = None if args.timeout is None else max(args.timeout - (time.perf_counter() - t0), 0.0)
    if left is not None and left <= 0:
        return None, None, f"the --timeout of {args.timeout:g} s was spent before {label}"
    res = simulate(pattern, "medium", sizes=sizes, timeout=left, start=start,
                   **{**_simulate_kw(args, pattern, half), "half": half})
    if not res.success:
        return None, None, (f"{label} stopped at the --timeout" if "timeout" in res.message
                            else f"{label} did not converge ({res.message})")
    R = measure_R(res)[0].R
    chain.append(f"{label}: R = {R:.4g} mm ({res.model.n_dofs} DOFs"
                 + (", from the level before" if res.start and not res.start["fallback"] else "") + ")")
    log.info("auto: %s", chain[-1])
    return res, R, None


def _face_check(pattern, args, half, base, h_min, t0, chain):
    """With --holes: refine the faces of the level ``base`` = (SimResult, label, h_mm, R), its
    largest element w/3 -> w/d for d in AUTO_FACE_DIVS at its creases' element size ``h_min``
    (mm), each level started from the one before, until two successive R agree to AUTO_RTOL.

    Called once the creases' levels agree.  Returns (outcome, change): outcome None when the
    first face level agrees with ``base`` (``base`` stands; change its change of R in %), else
    the (SimResult, label, reason, h_mm, warning) of :func:`_auto`: where two face levels agree,
    what :func:`_cross_check` makes of the coarser of them, or the finest that ran with a "not converged"
    warning, or ``base`` with a warning that the faces were not refined when none could run
    (more than AUTO_FACE_MAX_DOFS, the --timeout, no convergence); change then None.
    ``chain`` gets a line per face level."""
    prev = (base[0], base[1], pattern.w / 3.0, base[3])
    why_not = None
    for div in AUTO_FACE_DIVS:
        h_face = pattern.w / div
        label = f"{base[1]}, h_max=w/{div:g}"
        res, R, why_not = _extra_level(pattern, args, half, prev[0], (h_min, h_face), label, t0, chain)
        if why_not is not None:
            break
        change = 100 * abs(R - prev[3]) / abs(R)
        if change <= 100 * AUTO_RTOL:
            if prev[0] is base[0]:
                return None, change
            return _cross_check(pattern, args, half, prev, h_min, change, t0, chain), None
        last, prev = prev, (res, label, h_face, R)
    head = "; ".join(chain)
    if prev[0] is base[0]:
        warning = (f"R's convergence in the faces' element size was not checked ({why_not}): on N=3 l=12 w=10 "
                   "R falls by 11-12% from h_max = w/3 to w/36 (docs/sim.md, 'Known limits')")
        why = (f"auto: {base[1]} is converged in the creases' element size; the faces were not refined: "
               f"{why_not} ({head})")
        return (base[0], base[1], why, prev[2], warning), None
    why = (f"auto: R not converged to {100 * AUTO_RTOL:g}% within the meshes tried; reporting the finest "
           f"({head})" + (f"; {why_not}" if why_not else ""))
    warning = (f"R is not converged under mesh refinement: refining the faces ({last[1]} -> {prev[1]}) changed "
               f"it by {100 * abs(prev[3] - last[3]) / abs(prev[3]):.2g}%, more than {100 * AUTO_RTOL:g}% "
               f"({head}); the faces' ridges want elements of a few tenths of a mm (docs/sim.md, "
               "'Known limits')" + (f"; the refinement ended early: {why_not}" if why_not else ""))
    return (prev[0], prev[1], why, prev[2], warning), None


def _cross_check(pattern, args, half, level, h_min, face_change, t0, chain):
    """The faces' refinement agreed at ``level`` = (SimResult, label, h_mm, R), which has finer
    faces than the creases' check had: halve the creases' elements ``h_min`` there once more
    (from its state) and return :func:`_auto`'s (SimResult, label, reason, h_mm, warning).
    Measured 2026-12-14 (N=3 l=12 w=10 t=0.1, h_max = w/24 / w/36): h_min = r/3 -> r/6 moved R
    by 3.4 / 4.9% (benchmarks/results/sim_converged_thickness_faces.csv), where at w/3 r/6 ->
    r/12 had agreed: the two refinements do not commute."""
    res0, label0, h_face, R0 = level
    h_cross = h_min / 2.0
    label = f"h_min=r/{pattern.hole_radius / h_cross:.3g}, h_max={label0.split('h_max=')[-1]}"
    res, R, why_not = _extra_level(pattern, args, half, res0, (h_cross, h_face), label, t0, chain)
    if why_not is not None:
        why = (f"auto: {label0}: the faces' next finer mesh changes R by {face_change:.2g}% <= "
               f"{100 * AUTO_RTOL:g}%; the creases were not refined again there: {why_not} ({'; '.join(chain)})")
        warning = (f"R's convergence in the creases' element size at {label0} was not checked ({why_not}); on "
                   "N=3 l=12 w=10 t=0.1 h_min = r/3 -> r/6 moved R by 3-5% at h_max = w/24-w/36 (docs/sim.md, "
                   "'Known limits')")
        return res0, label0, why, h_face, warning
    change = 100 * abs(R - R0) / abs(R)
    head = "; ".join(chain)
    if change <= 100 * AUTO_RTOL:
        why = (f"auto: {label0} is converged: the faces' next finer mesh changes R by {face_change:.2g}%, "
               f"the creases' ({label}) by {change:.2g}% <= {100 * AUTO_RTOL:g}% ({head})")
        return res0, label0, why, h_face, None
    why = (f"auto: R not converged to {100 * AUTO_RTOL:g}% within the meshes tried; reporting the finest "
           f"({head})")
    warning = (f"R is not converged under mesh refinement: refining the creases again at the faces' size "
               f"({label0} -> {label}) changed it by {change:.2g}%, more than {100 * AUTO_RTOL:g}% ({head}) "
               "(docs/sim.md, 'Known limits')")
    return res, label, why, h_face, warning


#: most transverse creases simulate-accordion takes (N = 200 at coarse runs > 12 min)
MAX_N = 500

OUTPUT_FILES = ("state.ply", "result.json", "shape.png", "state.vtu", "state.fold", "pattern.svg")


def _solve(pattern, args, half):
    """(SimResult, resolution label, reason, h_mm, warning or None) for the flags; with --holes
    the holes mesh starts from medium without holes (:func:`_holes_start`)."""
    import time

    from .simulate import simulate

    if args.h_mm is None and args.resolution == "auto":
        return _auto(pattern, args, half)
    if args.holes and args.h_mm is None and args.resolution == "coarse":
        raise InputError("--holes needs a shell mesh: use --resolution medium/fine or --h-mm")
    t0 = time.perf_counter()
    start = _holes_start(pattern, args, half, args.timeout) if args.holes else None
    left = None if args.timeout is None else max(args.timeout - (time.perf_counter() - t0), 0.0)
    kw = _simulate_kw(args, pattern, half)
    if args.h_mm is not None:
        res = simulate(pattern, "medium", h_mm=args.h_mm, timeout=left, start=start, **kw)
        label, why = "h", f"--h-mm {args.h_mm} given"
    else:
        res = simulate(pattern, args.resolution, timeout=left, start=start, **kw)
        label, why = args.resolution, "requested"
    if res.start and not res.start["fallback"]:
        why += " (from medium without holes)"
    return res, label, why, args.h_mm, None


def _handler(args, out) -> dict:
    try:
        pattern = Pattern.from_mm_deg(args.N, args.l_mm, args.w_mm, args.t_mm, args.E_GPa, args.nu,
                                      args.psi0_deg, args.S0_mm)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    if pattern.N > MAX_N:
        # outside check (2026-12-13): --N 100000 was still building its model after 120 s,
        # outside the --timeout, which covers the folding only
        raise InputError(f"--N {pattern.N}: more than {MAX_N} transverse creases is beyond what this simulator "
                         "can fold (the paper's patterns have N <= 19)")
    if args.model == "half" and not pattern.symmetric_half:
        raise InputError(f"--model half needs an odd N (got N={pattern.N}); use --model full")
    if args.crease_band:
        if not args.holes:
            raise InputError("--crease-band needs --holes: the bands cross at the vertices, where the paper's "
                             "model has its holes, and the holes' mesh is the one whose elements resolve the bands")
        if args.k_N is not None:
            raise InputError("--crease-band takes the creases' stiffness from B and S0 (the band's width): "
                             "--k-N cannot be given with it")
        if args.h_mm is None and args.resolution == "coarse":
            raise InputError("--crease-band needs a shell mesh: use --resolution medium/fine or --h-mm")
        if args.thermal_creases:
            raise InputError("--crease-band with --thermal-creases is not modelled: the thermal strain's bars lie "
                             "on the crease lines, the bands' bending across them (untested together)")
    if args.holes:
        try:
            check_holes(pattern)
        except ValueError as exc:
            raise InputError(str(exc)) from None
    if args.linear_solver == "cholmod":
        try:
            import cvxopt.cholmod  # noqa: F401
        except ImportError:
            raise InputError("--linear-solver cholmod needs cvxopt (GPL-3, not installed with creaselab): "
                             "pip install cvxopt, or use --linear-solver qdldl") from None
    if args.linear_solver == "pardiso":
        from .newton import _pardiso_available

        if not _pardiso_available():
            raise InputError("--linear-solver pardiso needs pypardiso and MKL (installed with creaselab on "
                             "x86-64 only): pip install pypardiso, or use --linear-solver qdldl") from None
    half = {"auto": None, "half": True, "full": False}[args.model]
    out.check(OUTPUT_FILES)  # before the work: a file we may not replace is refused now
    if out.root is not None:  # a checkpoint-* creaselab did not write would be refused mid-run: now
        out.check(p.name for p in out.root.glob(f"{CHECKPOINT_PREFIX}*"))
    args.checkpoint = _checkpoint(out)
    if args.seeds > 1 and args.h_mm is None and args.resolution == "auto":
        raise InputError(f"--seeds {args.seeds} compares the equilibria of one mesh, and --resolution auto may "
                         "choose another mesh for each seed: give --resolution coarse, medium or fine, or --h-mm")
    runs = []
    first_seed = args.seed
    for seed in range(first_seed, first_seed + args.seeds):
        if args.seeds > 1:
            log.info("imperfection seed %d (%d of %d)", seed, seed - first_seed + 1, args.seeds)
        args.seed = seed
        try:
            runs.append((seed, *_solve(pattern, args, half)))
        except MeshTooLarge as exc:
            raise InputError(f"{exc}; --h-mm sets the largest element, a third of it at the creases") from None
    converged = [r for r in runs if r[1].success]
    chosen = min(converged, key=lambda r: r[1].energy["total"]) if converged else runs[0]
    seed, res, resolution, reason, h_mm, warning = chosen
    args.seed = seed
    if not res.success:
        hint = ("a larger --timeout (the same command again resumes from the last finished stage)"
                if out.root is not None and "timeout" in res.message else "a larger --timeout")
        which = "" if len(runs) == 1 else (
            f"none of the imperfection seeds {runs[0][0]}-{runs[-1][0]} converged ("
            + "; ".join(f"seed {r[0]}: {r[1].message}" for r in runs) + "); ")
        raise AnalysisError(f"{which}the solver did not converge ({res.message}, residual {res.residual_norm:.3g} N "
                            f"after {res.newton_iterations} Newton iterations); try --steps 10, a larger "
                            f"--max-iter, {hint}, or "
                            + ("a larger --h-mm (with --holes the creases' elements stay <= r/3)" if args.holes
                               else "a coarser --resolution"))
    result = summarize(res, resolution, reason, h_mm)
    result["params"]["holes"] = bool(args.holes)
    result["params"]["crease_model"] = "band" if args.crease_band else "hinge"
    result["params"]["linear_solver"] = res.linear_solver
    result["params"]["seed"] = seed
    if warning:
        result["warnings"].append(warning)
    result["paths"] = None
    if len(runs) > 1:
        result["paths"], warnings = paths_record(runs, seed)
        result["warnings"].extend(warnings)
    _write_outputs(res, result, out)
    if any("--timeout" in w for w in result["warnings"]):
        # --resolution auto's refinement stopped at the --timeout: the levels it had begun stay
        # resumable (the same command with a larger --timeout goes on from them)
        log.info("the checkpoints in %s are kept: the same command with a larger --timeout resumes the "
                 "refinement", out.root)
    else:
        for name in out.owned(CHECKPOINT_PREFIX):  # the results are written: the stages' scratch goes
            try:
                out.remove(name)
            except CommandError as exc:  # the results are complete: a scratch file left is no failure
                log.warning("%s", exc)
    return result


def paths_record(runs, chosen: int) -> tuple[dict, list[str]]:
    """The JSON's ``paths`` for ``--seeds``: per seed its R (null where the result's would be),
    total energy (J), Newton iterations, model, message and whether it resumed from
    checkpoints; the seed reported (``chosen``: the lowest energy among the converged
    ones), how many distinct equilibria the seeds reached (PATH_SAME_E, PATH_SAME_R), and R's
    range and spread relative to the reported R.  ``runs``: (seed, SimResult, ...) tuples.
    Returns the record and the warnings for the result: R moving by more than PATH_RTOL,
    seeds that did not converge."""
    from .observables import measure_R

    seeds, found = [], []
    for seed, res, *_ in runs:
        # R as the result reports it: null for a crease straight within its uncertainty or
        # zig-zagging (MeasuredR.to_dict), not the huge radius of a nearly straight fit
        R = measure_R(res)[0].to_dict("mm")["R_mm"] if res.success else None
        R = None if R is None or not np.isfinite(R) else float(R)
        E = float(res.energy["total"])
        seeds.append({"seed": seed, "converged": bool(res.success), "R_mm": R,
                      "energy_total_J": E * NMM_TO_J if res.success else None,
                      "newton_iterations": int(res.newton_iterations),
                      "model": "half" if res.model.is_half else "full", "message": res.message,
                      "resumed": res.resumed is not None})
        if res.success and not any(abs(E - E2) <= PATH_SAME_E * abs(E2) and (
                R == R2 or (R is not None and R2 is not None and abs(R - R2) <= PATH_SAME_R * abs(R2)))
                for E2, R2 in found):
            found.append((E, R))
    Rs = [d["R_mm"] for d in seeds if d["R_mm"] is not None]
    R0 = next(d["R_mm"] for d in seeds if d["seed"] == chosen)
    spread = (max(Rs) - min(Rs)) / R0 if Rs and R0 else None
    out = {"seeds": seeds, "chosen_seed": chosen, "rule": "the lowest total energy among the converged seeds",
           "n_equilibria": len(found), "R_mm_range": [min(Rs), max(Rs)] if Rs else None, "R_spread": spread}
    warnings = []
    if spread is not None and spread > PATH_RTOL:
        warnings.append(
            f"R depends on the folding path: {len(found)} equilibria over imperfection seeds "
            f"{runs[0][0]}-{runs[-1][0]}, "
            f"R = {min(Rs):.4g} to {max(Rs):.4g} mm ({spread:.1%} of the reported R); reported: the one of lowest "
            f"energy (seed {chosen}; the others in 'paths')")
    failed = [d for d in seeds if not d["converged"]]
    if failed:
        timed_out = any("timeout" in d["message"] for d in failed)
        warnings.append(
            f"imperfection seed(s) {', '.join(str(d['seed']) for d in failed)} did not converge; the result is the "
            "lowest-energy one of the others" + (
                " (a seed stopped by --timeout: the same command with a larger --timeout, with --out, resumes it "
                "and may report another seed)" if timed_out else ""))
    return out, warnings


def summarize(res, resolution: str = "medium", reason: str = "", h_mm: float | None = None) -> dict:
    """The JSON result of a converged SimResult (shared/CONVENTIONS.md keys first)."""
    from .observables import full_sheet, measure_R, psi_edge, twist_profile
    from .regime import classify_regime

    p = res.pattern
    m, pts = measure_R(res)
    x, X, faces, source = full_sheet(res)
    twist = twist_profile(res)
    regime = classify_regime(x, X, p, twist, decidable=res.mesh.cells != "crossed")
    if m.zigzag:  # the paper's regimes are shapes of a curving crease
        regime = dict(regime, regime=None, basis="the central crease zig-zags instead of curving (its vertices "
                      "turn both ways): none of the paper's regimes, which are shapes of a curved crease")
    pe = psi_edge(res)
    params = p.to_dict()
    params.update({"resolution": resolution, "h_mm": h_mm, "h_min_mm": float(res.mesh.h_min),
                   "model": "half" if res.model.is_half else "full",
                   "k_N": None if res.model.band is not None else res.model.k,  # bands: no hinge stiffness
                   "B_Nmm": res.model.B, "crease_strain": res.model.crease_strain})
    out = {
        "params": params,
        "R_mm": m.to_dict("mm")["R_mm"],
        "regime": regime["regime"],
        "crease_points": pts.tolist(),
        "psi_edge_dev2_deg2": pe["psi_edge_dev2_deg2"],
        "converged": bool(res.success),
        "n_dofs": int(res.model.n_dofs),
        "newton_iterations": int(res.newton_iterations),
        "energy": {k: v * NMM_TO_J for k, v in res.energy.items()},
        "energy_unit": "J, whole sheet",
    }
    out.update({k: v for k, v in m.to_dict("mm").items() if k not in out})
    out.update({
        "resolution": resolution,
        "resolution_reason": reason,
        "residual_norm_N": float(res.residual_norm),
        "saddle_escapes": int(res.saddle_escapes),
        "symmetry": res.symmetry,
        "mesh_sequencing": res.start,
        "psi_edge_deg": pe["psi_edge_deg"],
        "twist": twist,
        "regime_evidence": regime,
        "l_over_w": p.l / p.w,
        "paper_regime_prediction": "I" if p.l < 1.5 * p.w else ("II" if p.l < 9 * p.w else "III"),
        "stages": res.stages,
        "time_linear_solver_s": res.t_solve,
        "time_assembly_s": res.t_eval,
        "time_stability_s": res.t_stability,
        "stability": res.stability,
        "resumed": res.resumed,
        "warnings": list(m.warnings) + ([] if m.success else [m.message]) + _unchecked(res),
    })
    return out


def _unchecked(res) -> list[str]:
    """Warnings for the stability checks that did not run (sim.simulate: above
    ``max_dofs_stability`` DOFs): a state they did not test may be a saddle."""
    out = []
    if res.stability and res.stability.get("skipped"):
        out.append(f"the state was not tested for negative curvature (a saddle) after every folding stage: "
                   f"{res.stability['skipped']}")
    below = (res.stability or {}).get("final_below_threshold", 0)
    if below > 0:
        out.append(f"the final state is a saddle of the discrete model: {below} eigenvalue(s) of its Hessian "
                   "below the saddle threshold, left after the last stage (more saddles than the two escapes a "
                   "stage allows, or an escape that did not converge); a state of lower energy exists nearby "
                   "(docs/sim.md, 'Known limits')")
    elif below < 0:
        out.append("the final state's inertia could not be told (its Hessian's LDL^T factorisation failed): "
                   "it was not tested for negative curvature (a saddle)")
    if res.symmetry and res.symmetry.get("skipped"):
        out.append(f"the half model's mirror symmetry was not tested in the full model: {res.symmetry['skipped']}; "
                   "a state that breaks it (an instability antisymmetric about the middle transverse crease) is "
                   "not excluded (--model full solves the whole sheet)")
    return out


def _write_outputs(res, result: dict, out) -> None:
    if out.root is None:
        return
    from .export import crease_assignment, crease_svg, fold_dict, ply_bytes, write_shape_png, write_vtu
    from .hinge import fold_angle
    from .mesh import _hinges
    from .observables import full_sheet, mean_curvature

    x, X, faces, source = full_sheet(res)
    H = mean_curvature(x, X, faces, res.mesh.inside[source])
    out.write_bytes("state.ply", ply_bytes(x, faces, H))
    out.write_result("result.json", result)
    R_txt = (f"R={round(result['R_mm'], 2)} mm" if result["R_mm"] is not None
             else "zig-zag crease: no R" if result.get("crease_zigzag") else "R: none (see warnings)")
    title = f"N={res.pattern.N} l={res.pattern.l:g} w={res.pattern.w:g} mm  {R_txt}"
    out.write_with("shape.png", lambda path: write_shape_png(path, x, faces, H, title))
    try:
        out.write_with("state.vtu", lambda path: write_vtu(path, x, faces, H))
    except ImportError:
        log.warning("meshio not installed: state.vtu not written")
    hinges, boundary = _hinges(faces, len(x))
    phi = np.degrees(fold_angle(x[hinges[:, 0]], x[hinges[:, 1]], x[hinges[:, 2]], x[hinges[:, 3]]))
    # M / V from the crease pattern (an edge on a crease line is a crease however little it
    # folds; until 2026-12-13 it was one only when folded by > 5 deg, so a crease pattern
    # at Psi0 = 176 deg had no creases), F for the faces' own edges
    assign = crease_assignment(X, hinges[:, :2], res.pattern) + ["B"] * len(boundary)
    edges = np.vstack([hinges[:, :2], boundary[:, :2]])
    rest = 180.0 - res.pattern.psi0_deg
    asg = np.asarray(assign)
    target = np.select([asg == "M", asg == "V"], [-rest, rest], 0.0)
    fold = np.concatenate([phi, np.zeros(len(boundary))])
    import json

    out.write_text("state.fold", json.dumps(fold_dict(x, X, edges, assign, fold, faces, target)))
    out.write_text("pattern.svg", crease_svg(res.pattern))


def main(argv=None) -> int:
    """Entry point of ``simulate-accordion``; returns the exit code."""
    return run(_parser(), _handler, argv, resumable=lambda a: getattr(a, "out", None) is not None)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

