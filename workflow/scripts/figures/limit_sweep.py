"""Figure (chapter 5): required peak joint velocity and torque, as a fraction of their limits,
over the swept jump height and length (penalty plans of the sweep points of one robot).

One column per swept experiment (vertical: foot height h; forward: length l), rows: peak |qd| /
velocity limit and peak |tau| / torque limit (running knots) of the ``top`` most loaded joints
of that experiment (largest fraction over its points), with the limit (1) drawn. A point whose
plan did not converge or missed its task does not count: hollow marker. Where the feasibility
boundary of a swept experiment is known (``data/sweeps/{robot}/{experiment}_boundary.json``,
mode constrained, wbto.pipeline.boundary), its largest feasible value is drawn as a vertical
line (dotted: above / below the grid, where it is only a bound) and noted in the legend. Reads
the solution npz/json of each point and those boundary JSONs.
"""
import json
from pathlib import Path

import numpy as np

from wbto.analysis import plotting, sidecar
from wbto.analysis.io import actuated_joint_names
from wbto.analysis.limits import counts, load_plans


def peak_fractions(meta: dict, arrays: dict) -> dict:
    """Per actuated joint: peak |qd| / v_limit over all knots and peak |tau| / tau_limit over
    the running knots, ``{"velocity": (nu,), "torque": (nu,)}``."""
    us = np.asarray(arrays["us"], float)
    nu = us.shape[1]
    nq = 7 + nu
    v = np.asarray(arrays["xs"], float)[:, nq + 6:]
    running = np.asarray(arrays["knot_kind"]).astype(str) != "impulse"
    return {"velocity": np.max(np.abs(v), axis=0) / np.asarray(arrays["v_limit"], float),
            "torque": np.max(np.abs(us[running]), axis=0) / np.asarray(arrays["tau_limit"],
                                                                        float)}


def sweep_series(plans: list, top: int) -> dict:
    """Per experiment (first appearance): its leaf, the values, whether each plan counts, and per
    kind the ``top`` joints with the largest fraction over the points and their fractions."""
    out = {}
    for _, sweep, meta, arrays in sorted(plans, key=lambda p: float(p[1]["value"])):
        e = out.setdefault(sweep["experiment"], {"leaf": sweep["key"].rsplit(".", 1)[-1],
                                                 "values": [], "counts": [], "fractions": [],
                                                 "names": None})
        f = peak_fractions(meta, arrays)
        e["values"].append(float(sweep["value"]))
        e["counts"].append(bool(counts(meta)))
        e["fractions"].append(f)
        e["names"] = e["names"] or actuated_joint_names(meta, len(f["torque"]))
    for e in out.values():
        e["top"] = {}
        for kind in ("velocity", "torque"):
            F = np.array([f[kind] for f in e["fractions"]])  # (points, nu)
            order = np.argsort(-np.max(F, axis=0), kind="stable")[:top]
            e["top"][kind] = {e["names"][j]: F[:, j].tolist() for j in order}
    return out


def boundary_marks(boundaries: list) -> dict:
    """Per experiment: ``{value, label, style}`` of its largest feasible value (None when no
    value is feasible: nothing to mark)."""
    out = {}
    for b in boundaries:
        lo, case = b.get("largest_feasible"), b.get("case")
        if lo is None:
            continue
        if b.get("smallest_infeasible") is not None:
            label = (f"largest feasible {lo:.3f} m (bisected, infeasible "
                     f"{b['smallest_infeasible']:.3f})")
            style = "-"
        elif case == "above_grid":
            label, style = f"feasible up to {lo:.2f} m (whole grid)", ":"
        else:
            label, style = f"largest feasible {lo:.2f} m (grid; {case})", ":"
        out[b["experiment"]] = {"value": float(lo), "label": label, "style": style,
                                "case": case}
    return out


def load_boundaries(smk, robot: str) -> list:
    """Input ``boundaries`` when the rule names it, else ``data/sweeps/{robot}/*_boundary.json``
    if present."""
    files = smk.input.get("boundaries", None)
    if files is None:
        files = sorted(Path("data/sweeps", robot).glob("*_boundary.json")) if robot else []
    files = [files] if isinstance(files, str) else list(files)
    return [json.loads(Path(p).read_text()) for p in files]


def main(smk) -> None:
    from wbto.analysis.io import log_of, logged

    with logged(log_of(smk)):
        plans = load_plans(smk.input.solutions, smk.input.arrays)
        series = sweep_series(plans, int(smk.params.top))
        robot = plans[0][0] if plans else ""
        marks = boundary_marks(load_boundaries(smk, robot))
        plotting.use_style()
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, max(len(series), 1), figsize=(4.2 * max(len(series), 1), 5.2),
                                 squeeze=False, sharey="row")
        labels = {"velocity": "peak |qd| / limit", "torque": "peak |tau| / limit"}
        symbols = {"height": "h", "length": "l"}
        for c, (exp, e) in enumerate(series.items()):
            x = np.array(e["values"])
            ok = np.array(e["counts"])
            for r, kind in enumerate(("velocity", "torque")):
                ax = axes[r][c]
                for i, (name, fr) in enumerate(e["top"][kind].items()):
                    fr = np.array(fr)
                    ax.plot(x[ok], fr[ok], "o-", color=f"C{i}", label=name)  # counted plans
                    ax.plot(x[~ok], fr[~ok], "o", mfc="none", color=f"C{i}")
                ax.axhline(1.0, color="k", ls="--", lw=0.8)
                if exp in marks:  # the largest feasible value (mode constrained)
                    m = marks[exp]
                    ax.axvline(m["value"], color="0.3", ls=m["style"], lw=1.0,
                               label=m["label"] if r == 0 else None)
                ax.set_ylabel(labels[kind])
                ax.set_xlabel(f"{symbols.get(e['leaf'], e['leaf'])} (m)")
                ax.legend(fontsize=6, loc="upper left")
                if r == 0:
                    ax.set_title(exp)
        fig.suptitle(f"{robot}: required joint velocity and torque over the sweep (penalty); "
                     "dashed: limit; hollow: plan does not count")
        plotting.save(fig, smk.output.pdf, dpi=smk.params.dpi)
        sidecar.write(smk.output.json, {
            "figure": "limit_sweep", "robot": robot,
            "experiments": {exp: {"leaf": e["leaf"], "values": e["values"],
                                  "counts": e["counts"], "top": e["top"],
                                  "largest_feasible": marks.get(exp)}
                            for exp, e in series.items()}})


if "snakemake" in globals():
    main(snakemake)  # noqa: F821 (injected by Snakemake)
