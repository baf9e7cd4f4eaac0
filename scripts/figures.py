"""Regenerate the paper's simulation figures from our own simulator (issue 4).

    python scripts/figures.py runs  [LEVEL]   # write the run lists docs/figures/runs/LEVEL/*.csv
    python scripts/figures.py sweep [LEVEL] [GROUP ...]   # sweep-accordion over each list
    python scripts/figures.py plot  [LEVEL]   # PNG + CSV per figure, docs/figures/claims_LEVEL.json

``make figures`` does the three for both levels.  The sweep is resumable: rerunning it
skips every record already in docs/figures/sweep.sqlite, so the figures can be extended
run by run.

LEVEL is the mesh: a graded shell whose largest element is h = w / 2.2 (``w2.2``, the
default; its figures are docs/figures/*.png) or h = w / 1.5 (``w1.5``, the first level of
``simulate-accordion --resolution auto``; figures in docs/figures/w1.5/).  h scales with
w, so a pattern scaled in l and w is meshed alike.  The stability-map runs vary the
resolution on purpose and are the same for both levels.  Every claim is computed at both
levels: their difference is the mesh's share of the uncertainty (docs/reproduction.md).
Nothing here knows the paper's numbers: the lines l = 1.5 w and l = 9 w of Fig. 6 are
drawn for reference only.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures"
RUNS = FIG / "runs"
DB = FIG / "sweep.sqlite"
W = 14.3  # mm, the paper's face width
LEVELS = {"w2.2": 1 / 2.2, "w1.5": 1 / 1.5}
PRIMARY = "w2.2"
LEVEL = PRIMARY
H_REL = LEVELS[LEVEL]
OUTDIR = FIG


def set_level(name: str) -> None:
    """Select the mesh level of the run lists and the output folder."""
    global LEVEL, H_REL, OUTDIR
    if name not in LEVELS:
        raise SystemExit(f"level must be one of {sorted(LEVELS)}, got {name!r}")
    LEVEL, H_REL = name, LEVELS[name]
    OUTDIR = FIG if name == PRIMARY else FIG / name
TIMEOUT_S = 420
COLUMNS = ["N", "l_mm", "w_mm", "t_mm", "psi0_deg", "resolution", "h_mm", "holes"]


def _run(N, l, w=W, t=0.1, psi0=90.0, resolution="medium", h_rel="level", holes=False) -> dict:
    h_rel = H_REL if h_rel == "level" else h_rel
    h = "" if h_rel is None else round(h_rel * w, 6)
    return {"N": N, "l_mm": round(l, 4), "w_mm": w, "t_mm": t, "psi0_deg": psi0, "resolution": resolution,
            "h_mm": h, "holes": holes}


L_OVER_W_FIG2 = (1.0, 2.0, 3.0, 4.5, 6.0)
L_FIG3 = (10.0, 14.3, 20.0, 28.6, 42.9, 64.35, 100.0, 150.0, 200.0)
W_FIG2 = (7.0, 10.0, 14.3, 20.0, 28.6)
L_FIG6 = (10.0, 20.0, 40.0, 80.0, 160.0)
PSI0 = (60.0, 90.0, 120.0, 150.0, 165.0)
THICK = (0.02, 0.05, 0.1, 0.2)
STAB_N = (5, 9, 13)
STAB_LW = (1.0, 3.0, 9.0)
STAB_RES = (("coarse", None), ("medium", 1 / 1.5), ("medium", 1 / 2.2), ("medium", None))


def run_lists() -> dict[str, list[dict]]:
    """The runs of every figure group (the order of the groups is the order they are swept)."""
    lists = {
        "fig2": [_run(N, lw * W) for N in (7, 13, 21, 31) for lw in L_OVER_W_FIG2]
        + [_run(13, 3.0 * W, w) for w in W_FIG2],
        "fig3_fig5b": [_run(N, l) for N in (9, 13) for l in L_FIG3],
        "fig5a": [_run(11, l, 25.0) for l in (25.0, 50.0, 100.0)],
        "fig6": [_run(13, l, w) for w in (7.0, 25.0) for l in L_FIG6],
        "psi0": [_run(13, 150.0, psi0=a) for a in PSI0],
        "thickness": [_run(13, 3.0 * W, t=t) for t in THICK],
        "holes": [_run(13, l, holes=hl) for l in (14.3, 42.9, 100.0) for hl in (False, True)],
        # the paper's N = 13 with holes exceeds the 420 s per run here (elements capped at a
        # third of the hole radius): the same comparison on a pattern that fits
        "holes_n5": [_run(5, l, holes=hl) for l in (14.3, 28.6) for hl in (False, True)],
        # cheapest first, so that an interrupted sweep leaves whole resolution levels
        "stability": [_run(N, lw * W, resolution=res, h_rel=hr) for res, hr in STAB_RES for N in STAB_N
                      for lw in STAB_LW],
    }
    return lists


def _list_path(name: str) -> Path:
    return RUNS / (f"{name}.csv" if name == "stability" else f"{LEVEL}/{name}.csv")


def write_runs() -> None:
    for name, rows in run_lists().items():
        path = _list_path(name)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="") as fh:
            wr = csv.DictWriter(fh, COLUMNS)
            wr.writeheader()
            wr.writerows(rows)
        print(f"{path}: {len(rows)} runs")


def sweep_command(name: str, workers: int = 2) -> list[str]:
    return ["sweep-accordion", "--list", str(_list_path(name).relative_to(ROOT)), "--db",
            "docs/figures/sweep.sqlite", "--workers", str(workers), "--timeout", str(TIMEOUT_S)]


def sweep(names=None, workers: int = 2) -> None:
    bindir = Path(sys.executable).parent
    for name in names or run_lists():
        cmd = sweep_command(name, workers)
        print("$", " ".join(cmd), flush=True)
        subprocess.run([str(bindir / cmd[0]), *cmd[1:]], cwd=ROOT, check=False)


# ----------------------------------------------------------------------------- plotting


def _records():
    sys.path.insert(0, str(ROOT))
    from sim.sweep import canonical, open_db, param_key, records

    con = open_db(DB)
    recs = {r["key"]: r for r in records(con, status=None)}
    con.close()
    return recs, canonical, param_key


def _lookup(recs, canonical, param_key, row):
    r = recs.get(param_key(canonical({k: v for k, v in row.items() if v != ""})))
    return r


def _fit_power(x, y):
    """Least-squares slope of log y on log x with its standard error (None if < 3 points)."""
    import numpy as np

    x, y = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    if len(x) < 3:
        return None, None
    A = np.column_stack([x, np.ones_like(x)])
    coef, res, *_ = np.linalg.lstsq(A, y, rcond=None)
    dof = len(x) - 2
    s2 = float(np.sum((y - A @ coef) ** 2) / dof) if dof > 0 else float("nan")
    cov = s2 * np.linalg.inv(A.T @ A)
    return float(coef[0]), float(math.sqrt(cov[0, 0]))


def _write_csv(name, rows, cols):
    with open(OUTDIR / f"{name}.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, cols, extrasaction="ignore")
        wr.writeheader()
        for r in rows:
            wr.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})


def _table(group, recs, canonical, param_key):
    out = []
    for row in run_lists()[group]:
        rec = _lookup(recs, canonical, param_key, row)
        d = dict(row)
        if rec is None:
            d["status"] = "missing"
        else:
            d["status"] = rec["status"]
            d["elapsed_s"] = rec["elapsed_s"]
            d["message"] = rec["message"]
            res = rec["result"] or {}
            for k in ("R_mm", "regime", "psi_edge_dev2_deg2", "n_dofs", "newton_iterations", "rms_mm",
                      "arc_angle_deg", "kappa_discrete_per_mm"):
                d[k] = res.get(k)
            ci = res.get("R_ci95_mm")
            d["R_lo_mm"], d["R_hi_mm"] = (ci if isinstance(ci, list) and len(ci) == 2 else (None, None))
            ev = res.get("regime_evidence") or {}
            d["twist_contrast"] = ev.get("twist_contrast")
            d["edge_out_of_plane"] = max(ev["edge_out_of_plane"]) if ev.get("edge_out_of_plane") else None
            d["twist"] = res.get("twist")
        out.append(d)
    return out


BASE_COLS = ["N", "l_mm", "w_mm", "t_mm", "psi0_deg", "resolution", "h_mm", "holes", "status", "R_mm",
             "R_lo_mm", "R_hi_mm", "regime", "twist_contrast", "edge_out_of_plane", "psi_edge_dev2_deg2",
             "n_dofs", "newton_iterations", "elapsed_s", "message"]
REGIME_STYLE = {"I": ("o", "tab:blue"), "II": ("s", "tab:orange"), "III": ("^", "tab:red"), None: ("x", "0.4")}


def plot() -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    recs, canonical, param_key = _records()
    OUTDIR.mkdir(parents=True, exist_ok=True)
    claims = {}

    def ok(rows):
        return [r for r in rows if r["status"] == "ok" and r.get("R_mm")]

    # Fig. 2: R/l against l/w, fitted exponents
    rows = _table("fig2", recs, canonical, param_key)
    _write_csv("fig2", rows, BASE_COLS)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.2))
    exps_l = {}
    for N in (7, 13, 21, 31):
        rs = [r for r in ok(rows) if r["N"] == N and r["w_mm"] == W]
        if not rs:
            continue
        lw = np.array([r["l_mm"] / r["w_mm"] for r in rs])
        Rl = np.array([r["R_mm"] / r["l_mm"] for r in rs])
        ax[0].loglog(lw, Rl, "o-", label=f"N = {N}")
        b, sb = _fit_power([r["l_mm"] for r in rs], [r["R_mm"] for r in rs])
        exps_l[N] = (b, sb)
    bad = [r for r in rows if r["status"] == "failed" and r["w_mm"] == W]
    if bad:
        ax[0].plot([], [], "kx", label="not converged: " + ", ".join(f"N={r['N']} l/w={r['l_mm'] / W:g}" for r in bad))
    x = np.array([1.0, 6.0])
    ax[0].loglog(x, 3.0 * x ** (-2 / 3), "k--", lw=0.8, label="slope -2/3 (R ~ w^2/3 l^1/3), reference")
    ax[0].set_xlabel("l / w")
    ax[0].set_ylabel("R / l")
    ax[0].legend(fontsize=8)
    ax[0].set_title("Fig. 2: R / l against l / w (w = 14.3 mm)")
    rs = sorted({r["w_mm"]: r for r in ok(rows) if r["N"] == 13 and abs(r["l_mm"] - 3 * W) < 1e-6}.values(),
                key=lambda r: r["w_mm"])  # the w = 14.3 mm run is in both series: once
    a, sa = _fit_power([r["w_mm"] for r in rs], [r["R_mm"] for r in rs])
    if rs:
        ax[1].loglog([r["w_mm"] for r in rs], [r["R_mm"] for r in rs], "o-", color="tab:green",
                     label=f"N = 13, l = {3 * W:g} mm: slope {a:.2f} +/- {sa:.2f}" if a is not None else "N = 13")
    ax[1].set_xlabel("w (mm)")
    ax[1].set_ylabel("R (mm)")
    ax[1].legend(fontsize=8)
    ax[1].set_title("R against w at fixed l")
    fig.tight_layout()
    fig.savefig(OUTDIR / "fig2.png", dpi=120)
    plt.close(fig)
    claims["exponent_l"] = {str(N): {"value": b, "se": sb} for N, (b, sb) in exps_l.items()}
    claims["exponent_w"] = {"value": a, "se": sa, "N": 13, "l_mm": 3 * W}

    # Fig. 3 and 5b: R and (Psi_edge - Psi0)^2 against l
    rows = _table("fig3_fig5b", recs, canonical, param_key)
    _write_csv("fig3_fig5b", rows, BASE_COLS)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for N, ls in ((9, "-"), (13, "--")):
        rs = [r for r in ok(rows) if r["N"] == N]
        ax.plot([r["l_mm"] for r in rs], [r["R_mm"] for r in rs], ls, color="0.5", lw=0.8)
        for r in rs:
            m, c = REGIME_STYLE.get(r["regime"], REGIME_STYLE[None])
            ax.plot(r["l_mm"], r["R_mm"], m, color=c, ms=7 if N == 13 else 5)
    for reg, (m, c) in REGIME_STYLE.items():
        ax.plot([], [], m, color=c, label=f"regime {reg}" if reg else "regime undecided")
    ax.plot([], [], "-", color="0.5", label="N = 9 (small), N = 13 (large, dashed)")
    for x_ref, ls_ref in ((1.5 * W, ":"), (9 * W, "-.")):
        ax.axvline(x_ref, color="0.7", ls=ls_ref, lw=0.8)
    ax.plot([], [], ":", color="0.7", label="paper's l1 = 1.5 w, l2 = 9 w (reference only)")
    ax.set_xlabel("l (mm)")
    ax.set_ylabel("R (mm)")
    ax.set_title("Fig. 3: R against l, w = 14.3 mm")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUTDIR / "fig3.png", dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    rs = [r for r in ok(rows) if r["N"] == 13 and r.get("psi_edge_dev2_deg2") is not None]
    ax.plot([r["l_mm"] for r in rs], [r["psi_edge_dev2_deg2"] for r in rs], "o-")
    ax.set_xlabel("l (mm)")
    ax.set_ylabel("mean (Psi_edge - Psi0)^2 (deg^2)")
    ax.set_title("Fig. 5b: N = 13, w = 14.3 mm")
    fig.tight_layout()
    fig.savefig(OUTDIR / "fig5b.png", dpi=120)
    plt.close(fig)
    claims["regimes_fig3"] = {str(N): [(r["l_mm"], r["regime"]) for r in ok(rows) if r["N"] == N] for N in (9, 13)}
    rs13 = ok([r for r in rows if r["N"] == 13])
    claims["regime_transitions_N13"] = _transitions(rs13)

    # Fig. 5a: twist eta(s)
    rows = _table("fig5a", recs, canonical, param_key)
    _write_csv("fig5a", rows, BASE_COLS)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    curves = []
    for r in ok(rows):
        tw = r.get("twist") or {}
        if tw.get("s_mm") and tw.get("eta_right"):
            eta = 0.5 * (np.asarray(tw["eta_right"]) + np.asarray(tw["eta_left"]))
            ax.plot(np.asarray(tw["s_mm"]) / r["w_mm"], eta, label=f"l = {r['l_mm']:g} mm")
            curves.extend({"l_mm": r["l_mm"], "s_mm": s, "eta": e} for s, e in zip(tw["s_mm"], eta, strict=True))
    with open(OUTDIR / "fig5a_eta.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, ["l_mm", "s_mm", "eta"])
        wr.writeheader()
        wr.writerows(curves)
    ax.set_xlabel("s / w")
    ax.set_ylabel("eta = w dphi/ds (dimensionless)")
    ax.set_title("Fig. 5a: twist along the face, N = 11, w = 25 mm")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUTDIR / "fig5a.png", dpi=120)
    plt.close(fig)

    # Fig. 6: phase diagram in the l-w plane
    rows = _table("fig6", recs, canonical, param_key)
    extra = [r for r in _table("fig3_fig5b", recs, canonical, param_key) if r["N"] == 13]
    _write_csv("fig6", rows + extra, BASE_COLS)
    fig, ax = plt.subplots(figsize=(6, 4.6))
    for r in rows + extra:
        if r["status"] != "ok":
            ax.plot(r["w_mm"], r["l_mm"], "k.", ms=4)
            continue
        m, c = REGIME_STYLE.get(r["regime"], REGIME_STYLE[None])
        ax.plot(r["w_mm"], r["l_mm"], m, color=c, ms=8)
    w = np.linspace(5, 30, 10)
    ax.plot(w, 1.5 * w, "k--", lw=0.8, label="l = 1.5 w (paper, reference only)")
    ax.plot(w, 9 * w, "k:", lw=0.8, label="l = 9 w (paper, reference only)")
    for reg, (m, c) in REGIME_STYLE.items():
        ax.plot([], [], m, color=c, label=f"ours: regime {reg}" if reg else "ours: undecided")
    ax.plot([], [], "k.", label="not converged")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("w (mm)")
    ax.set_ylabel("l (mm)")
    ax.set_title("Fig. 6: phase diagram, N = 13")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(OUTDIR / "fig6.png", dpi=120)
    plt.close(fig)
    claims["regime_transitions_by_w"] = {str(w): _transitions([r for r in ok(rows + extra) if r["w_mm"] == w])
                                         for w in (7.0, 14.3, 25.0)}

    # supplementary: Psi0, thickness, holes
    for group, key, xlabel in (("psi0", "psi0_deg", "Psi0 (deg)"), ("thickness", "t_mm", "t (mm)")):
        rows = _table(group, recs, canonical, param_key)
        _write_csv(group, rows, BASE_COLS)
        fig, ax = plt.subplots(figsize=(5.5, 4))
        rs = ok(rows)
        ax.plot([r[key] for r in rs], [r["R_mm"] for r in rs], "o-")
        if group == "thickness":
            ax.set_xscale("log")
        else:
            ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("R (mm)")
        ax.set_title(f"R against {xlabel.split()[0]}: N = 13, l = {rows[0]['l_mm']:g} mm, w = 14.3 mm")
        fig.tight_layout()
        fig.savefig(OUTDIR / f"{group}.png", dpi=120)
        plt.close(fig)
        claims[group] = [(r[key], r["R_mm"]) for r in rs]
    rows = _table("holes", recs, canonical, param_key) + _table("holes_n5", recs, canonical, param_key)
    _write_csv("holes", rows, BASE_COLS)
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for N, col in ((13, "tab:blue"), (5, "tab:green")):
        for hl, m in ((False, "o-"), (True, "s--")):
            rs = [r for r in ok(rows) if r["holes"] == hl and r["N"] == N]
            if rs:
                ax.plot([r["l_mm"] for r in rs], [r["R_mm"] for r in rs], m, color=col,
                        label=f"N = {N}, " + ("holes" if hl else "no holes"))
    bad = [r for r in rows if r["status"] == "failed"]
    if bad:
        ax.plot([], [], "kx", label="not converged in 420 s: " + ", ".join(
            f"N={r['N']} l={r['l_mm']:g}{' holes' if r['holes'] else ''}" for r in bad))
    ax.set_xlabel("l (mm)")
    ax.set_ylabel("R (mm)")
    ax.set_title("Holes of radius sqrt(2) S0 at the vertices, w = 14.3 mm")
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(OUTDIR / "holes.png", dpi=120)
    plt.close(fig)
    claims["holes"] = [(r["N"], r["l_mm"], r["holes"], r["R_mm"]) for r in ok(rows)]
    claims["holes_failed"] = [(r["N"], r["l_mm"], r["holes"], r["message"]) for r in rows if r["status"] == "failed"]

    level_rows = [r for g in ("fig2", "fig3_fig5b", "fig5a", "fig6", "psi0", "thickness", "holes", "holes_n5")
                  for r in _table(g, recs, canonical, param_key)]
    claims["regime_III_runs"] = sorted({(r["N"], r["l_mm"], r["w_mm"], r["t_mm"], r["psi0_deg"], r["holes"],
                                         r["edge_out_of_plane"]) for r in level_rows if r.get("regime") == "III"})
    claims["stability"] = _stability(recs, canonical, param_key, plt, np)
    claims["level"] = LEVEL
    (FIG / f"claims_{LEVEL}.json").write_text(json.dumps(claims, indent=1) + "\n")
    (FIG / f"claims_{LEVEL}.md").write_text(claims_table(claims))
    return claims


def _fmt(v, nd=3):
    return "-" if v is None else (f"{v:.{nd}g}" if isinstance(v, float) else str(v))


def claims_table(c: dict) -> str:
    """Markdown table of the paper's claims against this level's numbers."""
    el = c.get("exponent_l", {})
    ew = c.get("exponent_w", {})
    rows = [("R ~ l^(1/3) at fixed w (Fig. 2)", "exponent 1/3 = 0.333 (N >= 7)",
             "; ".join(f"N={N}: {_fmt(v['value'])} +/- {_fmt(v['se'], 2)}" for N, v in el.items())),
            ("R ~ w^(2/3) at fixed l (Fig. 2)", "exponent 2/3 = 0.667",
             f"N=13, l={_fmt(ew.get('l_mm'))} mm: {_fmt(ew.get('value'))} +/- {_fmt(ew.get('se'), 2)}")]
    tr = c.get("regime_transitions_by_w", {})
    rows.append(("l1 (single facet -> faceting)", "l1 ~ 1.5 w",
                 "; ".join(f"w={w}: l1/w in ({_fmt(v['I->II'][0])}, {_fmt(v['I->II'][1])}]" if "I->II" in v
                           else f"w={w}: no I -> II seen" for w, v in tr.items())))
    iii = c.get("regime_III_runs", [])
    rows.append(("l2 (faceting -> buckling)", "l2 ~ 9 w",
                 "; ".join(f"w={w}: " + (f"first III at l/w = {_fmt(v['III'])}" if "III" in v else "no III")
                           for w, v in tr.items())
                 + ("; regime III in any run: " + (", ".join(
                     f"N={r[0]} l={_fmt(r[1])} w={_fmt(r[2])} (edge {_fmt(r[6], 2)})" for r in iii) or "none"))))
    ps = c.get("psi0", [])
    rows.append(("R rises with Psi0, to infinity at 180 deg", "non-linear increase",
                 ", ".join(f"{_fmt(a)} deg: {_fmt(R)} mm" for a, R in ps)))
    th = c.get("thickness", [])
    if th:
        Rs = [R for _, R in th if R]
        spread = (max(Rs) - min(Rs)) / (sum(Rs) / len(Rs)) if Rs else None
        rows.append(("R nearly independent of t (20-200 um)", "marginal effect",
                     ", ".join(f"t={_fmt(t)} mm: {_fmt(R)} mm" for t, R in th)
                     + f" (spread {_fmt(100 * spread, 2)}% of the mean)" if spread is not None else ""))
    ho = c.get("holes", [])
    pairs = {}
    for N, l_mm, hl, R in ho:
        pairs.setdefault((N, l_mm), {})[hl] = R
    failed = {(N, l_mm) for N, l_mm, hl, _ in c.get("holes_failed", []) if hl}
    rows.append(("holes of radius sqrt(2) S0 change R little", "minimal effect",
                 "; ".join(f"N={N} l={_fmt(l)}: {_fmt(v.get(False))} -> "
                           + ("not converged in 420 s" if (N, l) in failed else f"{_fmt(v.get(True))} mm")
                           + (f" ({_fmt(100 * (v[True] / v[False] - 1), 2)}%)" if v.get(True) and v.get(False) else "")
                           for (N, l), v in sorted(pairs.items()))))
    out = [f"Level {c.get('level')} (docs/figures/claims_{c.get('level')}.json)", "",
           "| claim | paper | ours |", "|---|---|---|"]
    out += [f"| {a} | {b} | {d} |" for a, b, d in rows]
    return "\n".join(out) + "\n"


def _transitions(rows):
    """First l/w of each regime along l and, for II and III, the bracket of the
    transition: (largest l/w of the previous regime below it, first l/w of it)."""
    seq = [(r["l_mm"] / r["w_mm"], r["regime"]) for r in sorted(rows, key=lambda r: r["l_mm"]) if r["regime"]]
    first = {}
    for lw, reg in seq:
        first.setdefault(reg, lw)
    for reg, prev in (("II", "I"), ("III", "II")):
        if reg in first:
            below = [lw for lw, g in seq if g == prev and lw < first[reg]]
            first[f"{prev}->{reg}"] = [max(below) if below else None, first[reg]]
    return first


def _stability(recs, canonical, param_key, plt, np):
    rows = _table("stability", recs, canonical, param_key)
    for r in rows:
        r["level"] = "coarse" if r["resolution"] == "coarse" else (
            "medium" if r["h_mm"] == "" else f"h=w/{W / float(r['h_mm']) * (r['w_mm'] / W):.1f}")
    _write_csv("stability", rows, BASE_COLS + ["level"])
    levels = ["coarse", "h=w/1.5", "h=w/2.2", "medium"]
    cases = [(N, lw) for N in STAB_N for lw in STAB_LW]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.4))
    auto_choice = {}
    for j, (N, lw) in enumerate(cases):
        Rs = {}
        for i, lev in enumerate(levels):
            r = next((r for r in rows if r["N"] == N and abs(r["l_mm"] - lw * W) < 1e-6 and r["level"] == lev),
                     None)
            if r is None:
                continue
            if r["status"] == "missing":
                ax[0].scatter(j, i, marker=".", c="0.6", s=20)
                ax[0].annotate("not run", (j, i - 0.3), fontsize=5, ha="center", color="0.5")
                continue
            if r["status"] == "ok":
                it = r["newton_iterations"] or 0
                ax[0].scatter(j, i, s=30 + it / 4, c="tab:green", alpha=0.7)
                ax[0].annotate(f"{it}", (j, i), fontsize=6, ha="center", va="center")
                Rs[lev] = r["R_mm"]
            else:
                ax[0].scatter(j, i, marker="x", c="tab:red", s=60)
                ax[0].annotate((r.get("message") or r["status"])[:12], (j, i - 0.3), fontsize=5, ha="center")
        # --resolution auto: the coarsest shell level whose R agrees with the next finer within 1%
        chosen = None
        chain = [lev for lev in levels[1:] if lev in Rs]
        for a_, b_ in zip(chain, chain[1:], strict=False):
            if abs(Rs[a_] - Rs[b_]) <= 0.01 * abs(Rs[b_]):
                chosen = a_
                break
        auto_choice[f"N={N} l/w={lw:g}"] = {"R_mm": Rs, "auto_converged_at": chosen}
        if chosen:
            ax[0].scatter(j, levels.index(chosen), s=260, facecolors="none", edgecolors="k")
        if "medium" in Rs:
            ax[1].plot([levels.index(k) for k in Rs], [Rs[k] / Rs["medium"] for k in Rs], "o-",
                       label=f"N={N}, l/w={lw:g}")
    ax[0].set_yticks(range(len(levels)), levels)
    ax[0].set_xticks(range(len(cases)), [f"N={N}\nl/w={lw:g}" for N, lw in cases], fontsize=7)
    n_conv = sum(1 for v in auto_choice.values() if v["auto_converged_at"])
    ax[0].set_title("Newton iterations (green, number), failures (red x, with the reason);\n"
                    f"circle: --resolution auto converged (1%) there ({n_conv} of {len(auto_choice)} cases)",
                    fontsize=9)
    failed = sorted((r["params"]["N"], r["params"]["l_mm"], r["params"]["w_mm"], r["params"]["h_mm"] or 0.0,
                     r["params"]["resolution"], r["params"]["holes"], (r["message"] or "")[:60])
                    for r in recs.values() if r["status"] == "failed")
    if failed:
        txt = "Runs of all figures that failed (reported as failures, no shape):\n" + "\n".join(
            f"N={N} l={l:g} w={w:g} {'h=' + format(h, '.3g') if h else res}{' holes' if hl else ''}: {m}"
            for N, l, w, h, res, hl, m in failed[:14])
        fig.text(0.01, -0.02, txt, fontsize=6, va="top", family="monospace")
    ax[1].set_xticks(range(len(levels)), levels)
    ax[1].set_ylabel("R / R(medium)")
    ax[1].set_title("R against resolution", fontsize=9)
    ax[1].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(OUTDIR / "stability.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return auto_choice


def _claim_cells(c: dict) -> list[str]:
    """One cell per claim row of claims_table, from a level's claims."""
    body = claims_table(c).strip().splitlines()[4:]
    return [row.split(" | ")[2].rstrip(" |") for row in body]


def update_reproduction() -> None:
    """Write the claim and stability tables of docs/reproduction.md from claims_*.json."""
    path = ROOT / "docs" / "reproduction.md"
    files = {lev: FIG / f"claims_{lev}.json" for lev in LEVELS}
    if not path.is_file() or not all(f.is_file() for f in files.values()):
        return
    c = {lev: json.loads(f.read_text()) for lev, f in files.items()}
    fine, coarse = _claim_cells(c["w2.2"]), _claim_cells(c["w1.5"])
    claims = [row.split(" | ")[:2] for row in claims_table(c["w2.2"]).strip().splitlines()[4:]]
    lines = [f"{a} | {b} | {f} | {g} |" for (a, b), f, g in zip(claims, fine, coarse, strict=True)]
    stab = []
    for case, v in c["w2.2"]["stability"].items():
        R = v["R_mm"]
        cells = [_fmt(R.get(k)) for k in ("coarse", "h=w/1.5", "h=w/2.2", "medium")]
        ratio = (f"{100 * (R['h=w/2.2'] / R['medium'] - 1):+.1f}%" if R.get("h=w/2.2") and R.get("medium") else "-")
        stab.append(f"| {case} | " + " | ".join(cells) + f" | {ratio} |")
    text = path.read_text()
    for marker, rows in (("CLAIM_ROWS", lines), ("STABILITY_ROWS", stab)):
        start, end = f"<!-- {marker} -->", f"<!-- /{marker} -->"
        if start in text and end in text:
            a, b = text.index(start) + len(start), text.index(end)
            text = text[:a] + "\n" + "\n".join(rows) + "\n" + text[b:]
    path.write_text(text)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    what = argv[0] if argv else "all"
    rest = argv[1:]
    levels = [rest.pop(0)] if rest and rest[0] in LEVELS else (list(LEVELS) if what == "all" else [PRIMARY])
    for level in levels:
        set_level(level)
        if what in ("runs", "all"):
            write_runs()
        if what in ("sweep", "all"):
            sweep(rest or None)
        if what in ("plot", "all"):
            claims = plot()
            print(json.dumps({k: v for k, v in claims.items() if k != "stability"}, indent=1))
    if what in ("plot", "all"):
        update_reproduction()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
