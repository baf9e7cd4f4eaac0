"""Fold a flat accordion sheet along the paper's protocol and return its equilibrium.

mesh (sim.mesh) -> model (sim.assembly, sim.boundary) -> staged Newton (sim.protocol,
sim.newton), with a stability check after each stage: the eigenvalues of the Hessian
below the saddle threshold are counted by its inertia (an LDL^T factorisation) and, if there
are any, one of them is found by shift-invert Lanczos (scipy ``eigsh``, :func:`lowest_below`);
the state is then a saddle, and the solver is restarted from the state pushed along that
eigenvector (both signs tried, the lower energy kept).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from accordion.pattern import Pattern

from .assembly import Model, build_model, evaluate
from .boundary import rigid_constraints
from .checkpoint import Checkpoint, code_fingerprint, pack, run_key, unpack
from .mesh import Mesh, _hinges, accordion_mesh
from .newton import LINEAR_SOLVERS, LDLSolver, NewtonResult, newton, resolve_linear_solver
from .protocol import folding_stages, substages

__all__ = ["SimResult", "simulate", "make_model", "eigenvalues_below", "GTOL_REL"]

log = logging.getLogger("creaselab.sim")

# Newton converges when the largest nodal force is below GTOL_REL * k (pi - Psi0): k times
# the fold angle is the crease moment per unit length (N mm / mm = N), the scale of the
# nodal forces that fold the sheet.
GTOL_REL = 1e-6
# Negative-curvature test: an eigenvalue below -EIG_REL * B / h_min^2 * h_min^2 ... is taken
# as a saddle; scale of a bending eigenvalue of one element, N/mm.
EIG_REL = 1e-6


@dataclass(frozen=True)
class SimResult:
    """Equilibrium of a folded accordion.

    Attributes
    ----------
    pattern : Pattern
    mesh : Mesh
    model : Model
    x : (n, 3) float ndarray, mm
        Equilibrium positions of the mesh nodes (half model: the half y <= y_m).
    success : bool
    message : str
    newton_iterations : int
        Every Newton iteration done: the stages' solves (failed ones before a stage was split
        included), both signs of every push off a saddle, and the full model's solves after a
        mirror check (before 2026-12-14, fifteenth session: only the stages' and the kept solve
        of a stage's last escape or mirror switch).
    residual_norm : float, N
    energy : dict
        N mm by kind, for the whole sheet (a half model's energy doubled).
    stages : list of dict
        Per stage: s_central, s_transverse, nit (every Newton iteration the stage took, as in
        ``newton_iterations``; before 2026-12-14 the iterations of its last solve), residual,
        success.
    saddle_escapes : int
    t_solve, t_eval, elapsed : float, s
        Newton's time in the linear solver and in evaluations, over every solve counted in
        ``newton_iterations`` (not the saddle tests'), and the wall time of the run.
    start : dict or None
        When the folding started from another mesh's equilibrium (``simulate(start=...)``,
        mesh sequencing): that mesh's ``n_dofs`` and ``h_min_mm``, the start's own
        ``newton_iterations`` and ``elapsed_s`` (not in this result's), and ``fallback`` True
        when Newton did not converge from it and the protocol was run from flat instead.
    symmetry : dict or None
        For a half model: its mirror-symmetric states checked in the full model after every
        stage (:func:`_mirror_check`): ``checked_stages``, ``broken`` and, when the symmetric
        path was a saddle and was left (then ``model`` and ``mesh`` are the full model's, from
        that stage on), the stage, the negative pivots and lowest eigenvalue of the full
        Hessian there and the energies (N mm, whole sheet) of the symmetric and the new state;
        ``last_check``: the stage, negative pivots (and, where there were some, the saddle
        threshold, ``below_threshold``: how many eigenvalues lie below it, and the eigenvalue
        found below it - None when there is none) of the last check; ``skipped``: why the check did
        not run after a stage (the full model above ``max_dofs_stability``), absent when it
        always ran.
    linear_solver : str
        Newton's sparse solver that ran ('pardiso', 'qdldl' or 'cholmod').
    stability : dict or None
        With ``check_stability``: ``checked_stages``, the stages after which the state was
        tested for negative curvature (:func:`_escape_saddles`), ``skipped``, why it was
        not tested after some (the model above ``max_dofs_stability``), absent when it always
        was, and ``final_below_threshold``: how many eigenvalues of the final state's Hessian lie
        below the saddle threshold (:func:`eigenvalues_below`; 0: a minimum up to that
        tolerance; -1: not known; absent when the final state was not tested).
    t_stability : float, s
        Time in the stability tests: the saddle tests after the stages and of the final state
        (inertia counts, eigen-solves and their Hessians) and the mirror checks (the mirror
        image, the full model's Hessian, its inertia and eigen-solves), not the Newton solves
        that leave a saddle (those are in ``t_solve`` and ``t_eval``).
    resumed : dict or None
        When the run resumed from a checkpoint (``simulate(checkpoint=...)``): the stages the
        checkpoint had finished (``stages_done``, ``of``) and the iterations and seconds spent
        on them (``newton_iterations``, ``elapsed_s``).  The counts and times of the result
        (``newton_iterations``, ``t_solve``, ``t_eval``, ``t_stability``, ``elapsed``) include
        that earlier work; what a stopped process did after its last finished stage is lost.
    """

    pattern: Pattern
    mesh: Mesh
    model: Model
    x: np.ndarray
    success: bool
    message: str
    newton_iterations: int
    residual_norm: float
    energy: dict
    stages: list = field(default_factory=list)
    saddle_escapes: int = 0
    t_solve: float = 0.0
    t_eval: float = 0.0
    elapsed: float = 0.0
    symmetry: dict | None = None
    start: dict | None = None
    linear_solver: str = "qdldl"
    stability: dict | None = None
    t_stability: float = 0.0
    resumed: dict | None = None

    def __bool__(self) -> bool:
        return bool(self.success)


def make_model(pattern: Pattern, resolution: str = "medium", h_mm: float | None = None,
               half: bool | None = None, k: float | None = None, holes: bool = False,
               crease_strain: float = 0.0, sizes: tuple[float, float] | None = None,
               crease_band: bool = False) -> Model:
    """Mesh and model of a pattern (``sizes``: explicit (h_min, h_max), mm, see
    :func:`sim.mesh.accordion_mesh`; ``crease_band``: the crease-band model on a band-aligned
    mesh, see :func:`sim.assembly.build_model`).

    ``half=None``: the half model for odd N on shell meshes, the full model on the coarse
    mesh (measured: N=13 l=60 w=14.3 coarse, the half model left creases 4-5 unfolded, mean
    (Psi_edge - Psi0)^2 = 1489 deg^2 and 24x the full model's energy; on medium meshes half and
    full agree, tests/sim/test_simulate.py).
    """
    if half is None:
        half = pattern.symmetric_half and (resolution != "coarse" or h_mm is not None or sizes is not None)
    mesh = accordion_mesh(pattern, resolution, h_mm, half=half, holes=holes, sizes=sizes, band=crease_band)
    fixed = rigid_constraints(mesh, pattern.l)
    return build_model(mesh, E=pattern.E, nu=pattern.nu, t=pattern.t, psi0=pattern.psi0, S0=pattern.S0,
                       k=k, fixed=fixed, crease_strain=crease_strain, crease_band=crease_band)


def simulate(pattern: Pattern, resolution: str = "medium", *, h_mm: float | None = None,
             half: bool | None = None, k: float | None = None, n_steps: int = 5,
             max_iter: int = 500, timeout: float | None = None, imperfection: float = 1e-3,
             seed: int = 0, check_stability: bool = True, max_dofs_stability: int = 40000,
             model: Model | None = None, holes: bool = False, mirror_check: bool = True,
             crease_strain: float = 0.0, sizes: tuple[float, float] | None = None,
             start: SimResult | None = None, linear_solver: str = "auto",
             checkpoint: Checkpoint | None = None, crease_band: bool = False) -> SimResult:
    """Fold ``pattern`` from flat to its rest angles and return the equilibrium.

    Parameters
    ----------
    pattern : Pattern
    resolution : {'coarse', 'medium', 'fine'}
    h_mm : float, optional
        Element size instead of a named resolution.
    half : bool, optional
        Half model (odd N only); default: see :func:`make_model`.
    k : float, optional
        Crease stiffness per unit length, N (default B / (2 S0)).
    n_steps : int
        Increments per crease family (5: the paper's 20% steps).
    max_iter : int
        Newton iterations allowed per stage.
    timeout : float, optional
        Wall-clock seconds for the whole folding; beyond it the result is not converged.
    imperfection : float, mm
        Amplitude of a seeded random out-of-plane perturbation of the flat sheet (breaks
        the symmetries that would hide buckling).
    seed : int
    check_stability : bool
        Look for negative curvature after each stage (up to ``max_dofs_stability`` DOFs).
    holes : bool
        Holes of radius sqrt(2) S0 at the vertices (sim.mesh.accordion_mesh).
    mirror_check : bool
        With a half model (and ``check_stability``): after every stage, test the symmetric
        state for instabilities the mirror condition hides, in the full model, and fold on in
        the full model if it is a saddle there (:func:`_mirror_check`).  Skipped when
        ``model`` is given.
    crease_strain : float
        Strain along a mountain crease at full fold, valleys the opposite (0: none): the
        mid-surface strain of the paper's thermally folded creases,
        :func:`sim.crease_bars.thermal_crease_strain` (:mod:`sim.crease_bars`).
    sizes : (h_min, h_max), mm, optional
        Explicit element sizes at the creases and inside the faces, instead of
        ``resolution`` / ``h_mm`` (a refinement study, ``--holes --resolution auto``).
    start : SimResult, optional
        A converged, fully folded equilibrium of the same pattern on another (coarser) mesh:
        mesh sequencing (:mod:`sim.transfer`).  It is interpolated onto this mesh and only
        the last stage (1, 1) is solved (with the stability and mirror checks); a state that
        left the half model makes this one full.  If Newton does not converge from it, the
        protocol runs from flat (``SimResult.start['fallback']``).  Where the sheet has one
        equilibrium near the start this is the protocol's; where it has several the one
        reached depends on the start (measured 1-2.5% from the protocol's R, docs/sim.md,
        "Mesh sequencing").
    linear_solver : {'auto', 'pardiso', 'qdldl', 'cholmod'}
        Newton's sparse solver (:data:`sim.newton.LINEAR_SOLVERS`): MKL PARDISO's supernodal
        LDL^T ('auto' where pypardiso imports, x86-64, from 500 free DOFs up), QDLDL's
        simplicial LDL^T ('auto' elsewhere and on smaller models; BSD) or CHOLMOD's
        supernodal Cholesky (needs cvxopt, GPL-3).  Per factorisation PARDISO is 3.0x faster
        than QDLDL at 4k DOFs, 5.4x at 24k and 6.6x at 34k
        (benchmarks/results/sim_linear_solvers.md).  Which one ran is
        ``SimResult.linear_solver``.
    crease_band : bool
        The crease-band model (the paper's FEM): every crease a band of the plate 2 S0 wide
        with the rest curvature (pi - Psi0) / (2 S0) instead of a line hinge
        (:func:`sim.assembly.build_model`); ``k`` must be None; needs a shell mesh whose
        elements at the creases resolve the band (``holes`` sizes them to <= r/3 = 0.47 S0).
    checkpoint : sim.checkpoint.Checkpoint, optional
        Save the run after every stage it finishes and, when a checkpoint of a run with the
        same arguments (everything but ``timeout``) is there, resume from it: the stages it
        records are not folded again (:mod:`sim.checkpoint`; ``SimResult.resumed``).  Not
        with a hand-made ``model``.
    """
    resolve_linear_solver(linear_solver)  # an unknown name: ValueError before any work
    t_start = time.perf_counter()
    deadline = None if timeout is None else t_start + timeout
    hand_made = model is not None
    if model is not None:
        mirror_check = False  # a hand-made model: no full counterpart to build
    if start is not None:
        if start.pattern != pattern:
            raise ValueError("start must be an equilibrium of the same pattern")
        if not (start.success and start.stages and start.stages[-1]["s_central"] == 1.0
                and start.stages[-1]["s_transverse"] == 1.0):
            raise ValueError("start must be a converged, fully folded SimResult")
        if not start.model.is_half:
            half = False
    model = model or make_model(pattern, resolution, h_mm, half, k, holes, crease_strain, sizes, crease_band)
    mesh = model.mesh
    linear_solver = resolve_linear_solver(linear_solver, model.n_dofs)
    new_solver = LINEAR_SOLVERS[linear_solver]
    if start is not None:
        from .transfer import transfer_state

        x = transfer_state(start.x, start.mesh, mesh, pattern, model.fixed)
        stages = [(1.0, 1.0)]
        start_info = {"n_dofs": int(start.model.n_dofs), "h_min_mm": float(start.mesh.h_min), "fallback": False,
                      "newton_iterations": int(start.newton_iterations), "elapsed_s": float(start.elapsed)}
    else:
        rng = np.random.default_rng(seed)
        x = mesh.vertices.copy()
        free_z = np.setdiff1d(np.arange(mesh.n_vertices) * 3 + 2, model.fixed)
        x.ravel()[free_z] += imperfection * rng.uniform(-1.0, 1.0, len(free_z))
        stages = folding_stages(n_steps)
        start_info = None
    gtol = GTOL_REL * model.k * max(math.pi - pattern.psi0, 1e-3)
    max_step = _max_step(mesh, pattern)
    log.info("simulate: N=%d l=%g w=%g mm, %s model, %d nodes, %d free DOFs", pattern.N, pattern.l,
             pattern.w, "half" if model.is_half else "full", mesh.n_vertices, model.n_dofs)
    stages_log = []
    nit = 0
    t_solve = t_eval = t_check = 0.0
    escapes = 0
    prev = (0.0, 0.0)
    res: NewtonResult | None = None
    solver = new_solver()  # one symbolic factorisation for the whole folding
    full = None  # the full model, built when a half model's state is checked against it
    symmetry = {"checked_stages": 0, "broken": False} if (mirror_check and model.is_half) else None
    stability = {"checked_stages": 0} if check_stability else None
    counted = None  # eigenvalues below the saddle threshold at x, where the stage's check counted them
    done_stages = 0
    elapsed_before = 0.0
    resumed = None
    ck_name = ck_key = None
    # the arguments a fresh call of this run passes on unchanged (a damaged checkpoint's
    # restart, the fallback from a failed start)
    again_kw = dict(h_mm=h_mm, half=half, k=k, n_steps=n_steps, max_iter=max_iter, imperfection=imperfection,
                    seed=seed, check_stability=check_stability, max_dofs_stability=max_dofs_stability,
                    holes=holes, mirror_check=mirror_check, crease_strain=crease_strain, sizes=sizes,
                    linear_solver=linear_solver, crease_band=crease_band)
    if checkpoint is not None and not hand_made:
        ck_key = run_key(code_fingerprint(), pattern, resolution, h_mm, half, k, n_steps, max_iter, imperfection,
                         seed, check_stability, max_dofs_stability, holes, mirror_check, crease_strain, sizes,
                         linear_solver, None if start is None else start.x,
                         None if start is None else start.mesh.vertices, *(("crease_band",) if crease_band else ()))
        ck_name = f"checkpoint-{ck_key[:24]}.npz"
        snap = unpack(checkpoint.load(ck_name), ck_key)
        try:
            if snap is not None:
                xs, meta, arrays = snap
                if meta["full"] and model.is_half:
                    model = full = make_model(pattern, resolution, h_mm, False, k, holes, model.crease_strain, sizes,
                                              crease_band)
                    mesh = model.mesh
                    solver = new_solver()
                    max_step = _max_step(mesh, pattern)
                if xs.shape != (mesh.n_vertices, 3) or int(meta["n_dofs"]) != model.n_dofs:
                    raise ValueError("the checkpoint's state is not of this mesh")
                if "analysed_data" in arrays and hasattr(solver, "replay_analysis"):
                    import scipy.sparse as sp

                    solver.replay_analysis(sp.csr_matrix((arrays["analysed_data"], arrays["analysed_indices"],
                                                          arrays["analysed_indptr"]), shape=(xs.size,) * 2))
                x = xs
                done_stages = int(meta["done_stages"])
                nit, escapes, counted = int(meta["nit"]), int(meta["escapes"]), meta["counted"]
                t_solve, t_eval, t_check = float(meta["t_solve"]), float(meta["t_eval"]), float(meta["t_check"])
                elapsed_before = float(meta["elapsed"])
                prev = tuple(meta["prev"])
                stages_log, symmetry, stability = meta["stages"], meta["symmetry"], meta["stability"]
                res = NewtonResult(x.ravel(), bool(meta["success"]), meta["message"], 0, meta["residual"], math.nan)
                resumed = {"stages_done": done_stages, "of": len(stages), "newton_iterations": nit,
                           "elapsed_s": elapsed_before}
                log.info("simulate: resuming from the checkpoint after stage %d of %d (%s)", done_stages,
                         len(stages), _fmt(prev))
        except (KeyError, TypeError, ValueError) as exc:  # a damaged snapshot: fold from the start
            log.warning("simulate: the checkpoint %s is not usable (%s); folding from the start", ck_name, exc)
            return simulate(pattern, resolution, timeout=timeout, start=start,
                            checkpoint=_ignoring(checkpoint, ck_name), **again_kw)

    def save_checkpoint():
        """The run after a finished stage, for a later call to resume from."""
        if ck_name is None:
            return
        meta = {"full": full is not None and full is model, "done_stages": done_stages, "n_dofs": model.n_dofs,
                "nit": nit, "escapes": escapes, "counted": counted, "t_solve": t_solve, "t_eval": t_eval,
                "t_check": t_check, "elapsed": elapsed_before + time.perf_counter() - t_start,
                "prev": list(prev), "stages": stages_log, "symmetry": symmetry, "stability": stability,
                "success": bool(res.success), "message": res.message, "residual": float(res.residual_norm)}
        arrays = {}
        A = getattr(solver, "analysed", None)
        if A is not None and A.shape == (x.size, x.size):  # (every DOF: the fixed ones have unit rows)
            arrays = {"analysed_data": A.data, "analysed_indices": A.indices, "analysed_indptr": A.indptr}
        checkpoint.save(ck_name, pack(ck_key, x, meta, arrays))

    cut = None  # a solve the deadline stopped: its stage is not finished

    def count(done):
        """Every Newton solve's iterations and times into the run's and the stage's (before
        2026-12-14, fifteenth session, the discarded sign of a push, the first of two escapes and
        every escape's solver and evaluation times were not counted)."""
        nonlocal nit, t_solve, t_eval, stage_nit, cut
        for r in done:
            nit += r.nit
            stage_nit += r.nit
            t_solve += r.t_solve
            t_eval += r.t_eval
            if not r.success and "timeout" in r.message and cut is None:
                cut = r

    def escape(x):
        """The stage's saddle test and escapes (:func:`_escape_saddles`) on the current model,
        with their iterations, times, escapes and count taken into the run's."""
        nonlocal escapes, res, counted, t_check
        out = _escape_saddles(model, x, target, gtol, max_iter, max_step, deadline, solver)
        escapes += out.escapes
        counted = out.n_below
        t_check += out.t_check
        count(out.done)
        if out.res is not None:
            res = out.res
        return out.x

    for stage in stages[done_stages:]:
        todo = [stage]
        depth = 0
        stage_nit = 0
        while todo:
            target = todo.pop(0)
            res = _solve_stage(model, x, target, gtol, max_iter, max_step, deadline, solver)
            count([res])
            if not res.success and depth < 3 and "timeout" not in res.message and start is None:
                depth += 1
                log.info("  stage %s failed (%s); splitting it", _fmt(target), res.message)
                todo = substages(prev, target, 2) + todo
                continue
            if not res.success:
                break
            x = res.x.reshape(-1, 3)
            prev = target
            counted = None
            if check_stability and model.n_dofs > max_dofs_stability:
                stability["skipped"] = f"{model.n_dofs} DOFs, more than max_dofs_stability = {max_dofs_stability}"
            elif check_stability:
                stability["checked_stages"] += 1
                x = escape(x)
            if mirror_check and model.is_half and check_stability and 2 * model.n_dofs > max_dofs_stability:
                symmetry["skipped"] = (f"the full model (~{2 * model.n_dofs} DOFs) is larger than "
                                       f"max_dofs_stability = {max_dofs_stability}")
            elif mirror_check and model.is_half and check_stability:
                full = full or make_model(pattern, resolution, h_mm, False, k, holes, model.crease_strain, sizes,
                                          crease_band)
                symmetry["checked_stages"] += 1
                xf, info, r2, done, dt = _mirror_check(model, x, full, target, gtol, max_iter,
                                                       _max_step(full.mesh, pattern), deadline, new_solver)
                symmetry["last_check"] = info
                count(done)
                t_check += dt
                if r2 is not None:  # the symmetric path is a saddle: fold on in the full model
                    symmetry.update(info)
                    model, mesh, x, res = full, full.mesh, r2.x.reshape(-1, 3), r2
                    escapes += 1
                    solver = new_solver()
                    max_step = _max_step(mesh, pattern)
                    # the state reached in the full model is tested like any stage's: Newton
                    # from the pushed state can stop on another saddle (before 2026-12-14 it
                    # was not tested, and at the last stage nothing followed it)
                    x = escape(x)
            if cut is not None:
                # the deadline stopped a push off a saddle (or the mirror check's): the stage
                # is not finished - before 2026-12-14 (fifteenth session) it counted as
                # finished with the saddle left in place, and a last stage reported success
                res = cut
                break
        stages_log.append({"s_central": stage[0], "s_transverse": stage[1], "nit": stage_nit,
                           "residual": res.residual_norm, "success": res.success})
        log.info("stage central %3.0f%% transverse %3.0f%%: %s (%d its)", 100 * stage[0], 100 * stage[1],
                 res.message, stage_nit)
        if not res.success:
            x = res.x.reshape(-1, 3)
            break
        done_stages += 1
        save_checkpoint()
    if start is not None and not res.success and "timeout" not in res.message:
        log.info("simulate: Newton did not converge from the start state (%s); folding from flat", res.message)
        left = None if deadline is None else deadline - time.perf_counter()
        # (a hand-made model passed on would turn the checkpoints off: before 2026-12-14,
        # fifteenth session, the model was passed on without the mirror check)
        again = simulate(pattern, resolution, timeout=left, model=model if hand_made else None,
                         checkpoint=checkpoint, **again_kw)
        start_info["fallback"] = True
        # the failed attempt's stage record stays first: the stages' nit add up to the count
        return dataclasses.replace(again, newton_iterations=again.newton_iterations + nit,
                                   stages=stages_log + again.stages,
                                   t_solve=again.t_solve + t_solve, t_eval=again.t_eval + t_eval,
                                   t_stability=again.t_stability + t_check,
                                   elapsed=(again.resumed or {}).get("elapsed_s", 0.0) + time.perf_counter() - t_start,
                                   start=start_info)
    test_final = stability is not None and res.success and model.n_dofs <= max_dofs_stability
    t0 = time.perf_counter()
    ev = evaluate(model, x, 1.0, 1.0, order=2 if test_final and counted is None else 0)
    if test_final and counted is None:  # the Hessian is the final saddle test's
        t_check += time.perf_counter() - t0
    if test_final:
        # the inertia of H - threshold I counts every eigenvalue below the saddle threshold:
        # a saddle still there after the last stage shows (more than the two escapes a stage
        # allows, an escape that did not converge; docs/sim.md, "The saddle search could miss
        # a saddle": before 2026-12-14 the search took the eigenvalue nearest zero for the
        # lowest).  Where the last stage's check counted them at this state already (it
        # left no saddle, or found one it could not leave) that count is the final one: the
        # same Hessian and factorisation (before 2026-12-14, fourteenth session, it was
        # factored once more)
        if counted is None:
            t0 = time.perf_counter()
            counted = eigenvalues_below(ev.hess, _saddle_threshold(model)[0], new_solver)
            t_check += time.perf_counter() - t0
        stability["final_below_threshold"] = counted
    factor = 2.0 if model.is_half else 1.0
    energy = {kk: factor * v for kk, v in ev.by_kind.items()}
    energy["total"] = factor * ev.energy
    return SimResult(pattern, mesh, model, np.asarray(x).reshape(-1, 3), bool(res.success), res.message,
                     nit, res.residual_norm, energy, stages_log, escapes, t_solve, t_eval,
                     elapsed_before + time.perf_counter() - t_start, symmetry, start_info, linear_solver, stability,
                     t_check, resumed)


#: holes meshes: the largest change of an edge's end-to-end vector per Newton step, as a
#: fraction of the edge's rest length (sim.simulate._max_step)
REL_STEP = 0.25


def _max_step(mesh: Mesh, pattern: Pattern):
    """Step cap of the Newton iterations: a quarter of the smallest element for the largest
    change of one coordinate on shell meshes, a quarter of the face width on the coarse mesh;
    with holes at the vertices, ``cap(d)`` limiting every edge's relative displacement
    |d_i - d_j| / |X_i - X_j| to REL_STEP instead (a rotation of up to ~0.25 rad per step).

    A holes mesh's smallest elements ring the holes (r/3 to r/12), where the sheet moves nearly
    rigidly, and a cap at a quarter of them held every step to tens of um while the free edges
    travel millimetres: the N=13 l=60 w=14.3 ``--holes`` first stage ran 292 iterations in 247
    s without converging; with the relative cap it converges in 93.  Measured 2026-12-13 on N=3
    l=12 w=10, holes, half model (iterations with the smallest-element cap / a quarter of the
    hole radius / the relative cap): t = 0.3 at h_min = r/3: 266 / 159 / 142, at r/6: 446 /
    165 / 152; t = 0.1 at r/6: 1267 / 301 / 246 (111 / 33 / 31 s); R the same to the digits
    printed (63.632, 65.674, 68.443 mm) and the energies equal (71.398692, 63.485251, 4.504109
    N mm).  Shell meshes without holes keep the smallest-element cap: there a larger cap
    reached other equilibria (docs/sim.md, 'Known limits')."""
    if mesh.cells != "diagonal":
        return 0.25 * pattern.w
    if mesh.used is None:
        return 0.25 * float(np.min(np.diff(mesh.ys)))
    inner, boundary = _hinges(mesh.faces, mesh.n_vertices)
    e = np.vstack([inner[:, :2], boundary[:, :2]])  # every edge once
    L = np.linalg.norm(mesh.vertices[e[:, 1]] - mesh.vertices[e[:, 0]], axis=1)

    def cap(d: np.ndarray) -> float:
        d = d.reshape(-1, 3)
        rel = float(np.max(np.linalg.norm(d[e[:, 1]] - d[e[:, 0]], axis=1) / L))
        return 1.0 if rel <= REL_STEP else REL_STEP / rel

    return cap


def eigenvalues_below(H, threshold: float, new_solver=LDLSolver) -> int:
    """How many eigenvalues of the symmetric matrix H lie below ``threshold``: the negative
    pivots of the LDL^T factorisation of H - threshold I (Sylvester's law of inertia); -1
    when the factorisation cannot tell.

    Parameters
    ----------
    H : (n, n) sparse matrix
    threshold : float
        Same unit as H (N/mm for a Hessian of N mm in mm).
    new_solver : class of :data:`sim.newton.LINEAR_SOLVERS`
    """
    import scipy.sparse as sp

    return int(new_solver().negative_pivots((H - threshold * sp.identity(H.shape[0], format="csr")).tocsr()))


def _saddle_threshold(model: Model) -> tuple[float, float]:
    """(eigenvalue below which a state is a saddle, N/mm; smallest element size, mm)."""
    hmin = float(np.min(np.diff(model.mesh.ys)))
    return -EIG_REL * model.B / hmin**2, hmin


def _fmt(stage):
    return f"({100 * stage[0]:.0f}%, {100 * stage[1]:.0f}%)"


def _solve_stage(model, x, stage, gtol, max_iter, max_step, deadline, solve=None) -> NewtonResult:
    sc, st = stage
    solve = solve or LDLSolver()

    def fun(v):
        ev = evaluate(model, v.reshape(-1, 3), sc, st, order=2)
        return ev.energy, ev.grad, ev.hess

    def energy(v):
        return evaluate(model, v.reshape(-1, 3), sc, st, order=0).energy

    def gradient(v):
        ev = evaluate(model, v.reshape(-1, 3), sc, st, order=1)
        return ev.energy, ev.grad

    return newton(fun, energy, np.asarray(x).ravel(), gtol=gtol, max_iter=max_iter, solve=solve,
                  max_step=max_step, deadline=deadline, gradient=gradient)


def lowest_mode(model: Model, x: np.ndarray, stage=(1.0, 1.0), new_solver=None):
    """The Hessian's eigenvalue (N/mm) nearest a small negative shift, and its mode, on the
    free DOFs - the lowest one only when no positive eigenvalue lies nearer zero than the
    negative ones (a soft mode can hide a saddle, docs/sim.md "The saddle search could miss a
    saddle"; the stability checks use :func:`lowest_below`, which finds it).

    Shift-invert Lanczos about that shift; returns (nan, None) if ARPACK fails.
    The start vector is seeded and the mode's sign fixed (its largest component positive):
    ARPACK's own random start made the saddle escape, and so the state reached, differ
    between runs (measured 2026-12-12: N=7 l=15 w=10 at h = w/1.5 ended as one or the other
    of two mirror-image states in three fresh processes).  ``new_solver`` (a class of
    :data:`sim.newton.LINEAR_SOLVERS`) with a ``factorized`` method (PARDISO's) factors the
    shifted Hessian once for the Lanczos iterations; otherwise (None, QDLDL, CHOLMOD) ARPACK
    factors it with SuperLU, as before 2026-12-13, so that QDLDL's runs - the generated
    ground-truth states (compare.simulation.truth_state) - keep their bits: with QDLDL's
    factorisation here the N=9 l=100 w=14.3 state of tests/scan changed.  Measured
    2026-12-13 on the N=13 l=60 w=14.3 half model at the flat sheet (SuperLU / QDLDL /
    PARDISO): 3965 DOFs 0.36 / 0.09 / 0.13 s, 24281 DOFs (holes, r/3) 4.21 / 2.07 / 1.00 s,
    the same eigenvalue to 7 digits and the mode to 1e-10.
    """
    return _eig_nearest(evaluate(model, x, stage[0], stage[1], order=2).hess, None, new_solver)


def _eig_nearest(H, sigma: float | None, new_solver=None):
    """Shift-invert Lanczos: the eigenpair of H nearest ``sigma`` (None: just below zero,
    -1e-8 times the mean |diagonal|; seeded start, the mode's largest component positive);
    PARDISO's factorisation where ``new_solver`` has one, else ARPACK's SuperLU.  (nan, None)
    if ARPACK fails."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    if sigma is None:
        sigma = -1e-8 * float(np.mean(np.abs(H.diagonal())))
    v0 = np.random.default_rng(0).uniform(-1.0, 1.0, H.shape[0])
    opinv = None
    if new_solver is not None and hasattr(new_solver, "factorized"):
        solve = new_solver().factorized((H - sigma * sp.identity(H.shape[0], format="csr")).tocsr())
        opinv = spla.LinearOperator(H.shape, matvec=lambda b: solve(np.ravel(b)), dtype=float)
    try:
        vals, vecs = spla.eigsh(H, k=1, sigma=sigma, which="LM", tol=1e-6, maxiter=2000, v0=v0, OPinv=opinv)
    except (spla.ArpackNoConvergence, RuntimeError, ValueError):
        return math.nan, None
    v = vecs[:, 0]
    return float(vals[0]), v if v[np.argmax(np.abs(v))] > 0 else -v


def saddle_mode(model: Model, x: np.ndarray, stage=(1.0, 1.0), threshold: float | None = None, new_solver=None):
    """An eigenvalue (N/mm) of the Hessian at ``x`` below ``threshold`` (default the saddle
    threshold -EIG_REL B / h_min^2) and its mode, when there is one: :func:`lowest_below` on
    the model's Hessian at this stage.  Returns (eigenvalue, mode, number below)."""
    if threshold is None:
        threshold = _saddle_threshold(model)[0]
    H = evaluate(model, x, stage[0], stage[1], order=2).hess
    return lowest_below(H, threshold, new_solver)


def lowest_below(H, threshold: float, new_solver=None):
    """An eigenpair of a sparse symmetric H below ``threshold`` < 0, when there is one: the
    one nearest zero if that is below, else the lowest.

    First the eigenvalues below ``threshold`` are counted by the inertia of H - threshold I
    (:func:`eigenvalues_below`, one LDL^T factorisation): none, and H has none there -
    returns (nan, None, 0) without an eigen-solve.  Otherwise the eigenvalue nearest zero
    (:func:`lowest_mode`'s) is asked first, as before 2026-12-14, so that wherever that search
    found the saddle the escape and the state reached keep their bits.  When it is not below
    the threshold - a soft positive mode nearer zero hid the negative ones (measured on the
    N=13 l=60 w=14.3 holes state: nearest +3.3e-7 N/mm while four eigenvalues lie below -0.1
    N/mm; docs/sim.md "The saddle search could miss a saddle") - the lowest eigenvalue is
    bracketed by bisection on the inertia (decades down from the threshold until none lies
    below, then five geometric halvings: the bracket's ends within a factor 10^(1/32) =
    1.075) and found by shift-invert Lanczos at 1.01 times the bracket's lower end, below
    every eigenvalue, where the lowest is the one nearest the shift.  This is spectrum
    slicing by Sylvester's law of inertia, as in Ericsson and Ruhe (1980), "The spectral
    transformation Lanczos method", Math. Comp. 35.

    Parameters
    ----------
    H : (n, n) sparse symmetric matrix, N/mm
    threshold : float, N/mm, negative
    new_solver : class of :data:`sim.newton.LINEAR_SOLVERS`, optional
        Counts the inertia (default LDLSolver, QDLDL) and, with a ``factorized`` method
        (PARDISO's), factors the shifted H for the Lanczos iterations.

    Returns
    -------
    (eigenvalue, mode (n,) with its largest component positive, number of eigenvalues below
    ``threshold``; -1 if the inertia could not be told, then the eigenvalue nearest zero
    decides).  (nan, None, n) if ARPACK fails.
    """
    if not threshold < 0:
        raise ValueError(f"threshold must be negative, got {threshold!r}")
    counter = new_solver or LDLSolver
    n_below = eigenvalues_below(H, threshold, counter)
    if n_below == 0:
        return math.nan, None, 0
    lam, v = _eig_nearest(H, None, new_solver)
    if n_below < 0 or (v is not None and lam < threshold):
        return lam, v, n_below
    hi = threshold  # at least one eigenvalue below hi
    lo = 10.0 * hi
    for _ in range(30):
        if eigenvalues_below(H, lo, counter) == 0:
            break
        hi, lo = lo, 10.0 * lo
    else:
        log.warning("  %d eigenvalue(s) below %.3g N/mm, none found above %.3g: the saddle is not left",
                    n_below, threshold, lo)
        return math.nan, None, n_below
    for _ in range(5):
        mid = -math.sqrt(lo * hi)
        if eigenvalues_below(H, mid, counter) == 0:
            lo = mid
        else:
            hi = mid
    lam, v = _eig_nearest(H, 1.01 * lo, counter)
    if v is None:
        log.warning("  %d eigenvalue(s) below %.3g N/mm, but ARPACK found none: the saddle is not left",
                    n_below, threshold)
    return lam, v, n_below


def _push_both_ways(model, x, v, hmin, stage, gtol, max_iter, max_step, deadline, solver):
    """Newton at this stage from ``x`` pushed along the mode ``v`` by 0.1 ``hmin`` at its
    largest component, both signs: returns (the converged solve of lower energy or None, every
    NewtonResult done - for the run's iteration and time counts)."""
    v = v / np.max(np.abs(v)) * 0.1 * hmin
    best = None
    done = []
    for sgn in (1.0, -1.0):
        r = _solve_stage(model, np.asarray(x).ravel() + sgn * v, stage, gtol, max_iter, max_step, deadline, solver)
        done.append(r)
        if r.success and (best is None or r.energy < best.energy):
            best = r
    return best, done


def _ignoring(base: Checkpoint, skip: str) -> Checkpoint:
    """``base`` reading nothing under the name ``skip`` (an unusable snapshot there is then
    replaced by the fresh run's)."""
    return Checkpoint(lambda name: None if name == skip else base.load(name), base.save)


class Escapes(NamedTuple):
    """Outcome of :func:`_escape_saddles`."""

    #: (n, 3) state reached
    x: np.ndarray
    #: NewtonResult of the last escape, None without one
    res: NewtonResult | None
    #: saddles left
    escapes: int
    #: eigenvalues below the saddle threshold at ``x``; None where they were not counted there
    #: (after the last escape allowed)
    n_below: int | None
    #: every NewtonResult done (both signs of each push), for the run's counts
    done: list
    #: seconds in the saddle tests (inertia counts, eigen-solves, their Hessians)
    t_check: float


def _escape_saddles(model, x, stage, gtol, max_iter, max_step, deadline, solver=None, max_escapes=2):
    """Leave up to ``max_escapes`` saddles at this stage (:func:`saddle_mode`, then Newton
    from the state pushed along the mode, both signs, the lower energy kept:
    :func:`_push_both_ways`).

    Returns :class:`Escapes`."""
    escapes = 0
    res = None
    n_below = None
    done = []
    t_check = 0.0
    threshold, hmin = _saddle_threshold(model)
    for _ in range(max_escapes):
        t0 = time.perf_counter()
        lam, v, n_below = saddle_mode(model, x, stage, threshold, type(solver) if solver is not None else None)
        t_check += time.perf_counter() - t0
        if not (lam < threshold) or v is None:
            break
        log.info("  negative curvature (lowest eigenvalue %.3g N/mm): leaving the saddle", lam)
        best, tried = _push_both_ways(model, x, v, hmin, stage, gtol, max_iter, max_step, deadline, solver)
        done += tried
        if best is None:
            break
        x = best.x.reshape(-1, 3)
        res = best
        escapes += 1
        n_below = None  # a new state, not counted yet
    return Escapes(x, res, escapes, n_below, done, t_check)


def _mirror_image(model: Model, x: np.ndarray, full: Model) -> np.ndarray:
    """Positions of the full model's nodes for a half model's state completed by its mirror."""
    from scipy.spatial import cKDTree

    ym = model.mesh.mirror_y
    Xh, Xf = model.mesh.vertices, full.mesh.vertices
    upper = Xf[:, 1] > ym + 1e-9
    q = Xf[:, :2].copy()
    q[upper, 1] = 2.0 * ym - q[upper, 1]
    dist, j = cKDTree(Xh[:, :2]).query(q)
    if np.max(dist) > 1e-6:
        raise ValueError("the full mesh is not the mirror completion of the half mesh")
    out = np.asarray(x).reshape(-1, 3)[j].copy()
    out[upper, 1] = 2.0 * ym - out[upper, 1]
    return out


def _mirror_check(model, x, full, stage, gtol, max_iter, max_step, deadline, new_solver=LDLSolver):
    """Test a half model's symmetric equilibrium for instabilities the mirror hides.

    The half model only admits deformations symmetric about the middle transverse crease, so
    a state that is stable there can be a saddle of the whole sheet (antisymmetric modes: the
    paper's "buckle out of symmetry").  The state is completed by its mirror image in the full
    model, whose Hessian is factored (LDL^T, ``new_solver``'s inertia): no negative pivot means no negative
    eigenvalue (Sylvester's law of inertia) and the state is kept.  Otherwise an eigenvalue
    below the saddle threshold is looked for (:func:`lowest_below`); with one the state is
    pushed along that mode (both signs) and re-solved in the full model at this stage, and the
    full state is kept when its energy is lower.

    Returns (mirror-completed state, info dict, NewtonResult of the full model or None, every
    NewtonResult done in the full model, seconds in the test: the mirror image, the full
    Hessian, its inertia and eigen-solves).
    """
    t0 = time.perf_counter()
    xf = _mirror_image(model, x, full)
    ev = evaluate(full, xf, stage[0], stage[1], order=2)
    n_neg = new_solver().negative_pivots(ev.hess)  # -1: inertia unknown, ask the eigenvalue
    info = {"stage": [float(stage[0]), float(stage[1])], "negative_pivots": n_neg}
    if n_neg == 0:
        return xf, info, None, [], time.perf_counter() - t0
    threshold, hmin = _saddle_threshold(full)
    lam, v, n_below = lowest_below(ev.hess, threshold, new_solver)  # the Hessian evaluated above
    info.update({"lowest_eigenvalue_full_N_per_mm": None if math.isnan(lam) else lam,
                 "threshold_N_per_mm": threshold, "below_threshold": n_below})
    if not (lam < threshold) or v is None:
        return xf, info, None, [], time.perf_counter() - t0
    log.info("  stage %s: the symmetric state is a saddle of the whole sheet (lowest eigenvalue %.3g N/mm): "
             "folding on in the full model", _fmt(stage), lam)
    t_check = time.perf_counter() - t0
    best, done = _push_both_ways(full, xf, v, hmin, stage, gtol, max_iter, max_step, deadline, new_solver())
    if best is None or not best.energy < ev.energy:
        return xf, info, None, done, t_check
    info.update({"broken": True, "energy_symmetric_Nmm": float(ev.energy), "energy_Nmm": float(best.energy)})
    return xf, info, best, done, t_check
