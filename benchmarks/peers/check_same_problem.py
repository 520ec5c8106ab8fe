"""Do wbto's stage models and the Crocoddyl rebuild (croc_problem.py) compute the same thing?

Runs in the peer venv (``benchmarks/peers/.venv/bin/python``). For each problem (default: the
Talos forward and vertical jumps; RH5's too when ``WBTO_RH5_DIR`` is set) and each formulation
(``constrained``: costs + hard rows, the CSQP problem; ``penalty``: every term a cost, the
Box-FDDP problem) it evaluates both sides at the same (x, u) per knot, at three trajectories:

- ``nominal``: wbto's initial guess of the penalty config (``x0`` repeated, quasi-static torques);
- ``rollout``: the nonlinear rollout of those torques (wbto's rollout);
- ``perturbed``: the nominal guess with random tangent perturbations of the states (positions
  0.05, velocities 0.5) and torques (5 % of the torque limit), fixed seed.

Compared per knot: the next state ``f(x, u)`` (as ``f_croc ⊖ f_wbto``), the cost, the constraint
rows (wbto's ``g`` against Crocoddyl's rows mapped by croc_problem's row map) and, with
``--derivatives`` (default on), ``Fx``, ``Fu``, ``Lx``, ``Lu``, ``Lxx``, ``Luu``, ``Lxu``,
``Gx``, ``Gu``. Reported: the largest absolute difference and the largest relative one,
``|a - b| / max(|b|_inf, 1)`` per quantity and knot (the scale of the quantity at that knot).
Exit status 1 when a relative difference exceeds ``--tolerance`` (1e-10).

A second check, optional: ``--dump-wbto FILE`` (run with the *project* venv) writes wbto's
values (under pin 4.1.0) to an npz, and ``--compare-wbto FILE`` (peer venv) compares wbto under
pin 4.0.0 and the Crocoddyl rebuild against them (the two Pinocchio versions).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
# KINK: at the nominal guess the impact knot has zero velocity, so its contact impulses are
# exactly 0 and the friction rows f_z >= 0 of the quadratic barriers sit exactly on their bound.
# There the Gauss-Newton Hessian of a barrier is a matter of convention: Crocoddyl's
# ActivationModelQuadraticBarrier counts a row with r == bound as active (<=, >=), wbto's
# QuadraticBarrier does not (excess != 0). Values and gradients agree; in mode penalty at the
# nominal guess the Hessians (Lxx, Luu, Lxu) are reported but not held to the tolerance.
HESSIANS = ("Lxx", "Luu", "Lxu")
QUANTITIES = ("xnext", "cost", "g", "Fx", "Fu", "Lx", "Lu", "Lxx", "Luu", "Lxu", "Gx", "Gu")


def problems(with_rh5: bool):
    out = [("talos", "jump_forward"), ("talos", "jump_vertical")]
    if with_rh5:
        out += [("rh5", "jump_forward"), ("rh5", "jump_vertical")]
    return out


def describe(robot: str, experiment: str) -> dict:
    from wbto.config import load_config
    from wbto.pipeline.generate import describe as wbto_describe
    return wbto_describe(load_config(ROOT / "configs" / "robots" / f"{robot}.yaml", "robot"),
                         load_config(ROOT / "configs" / "experiments" / f"{experiment}.yaml",
                                     "experiment"))


def trajectories(desc, wproblem, robot, seed=0):
    from wbto.problems import initial_guess
    xs_n, us = initial_guess(desc, wproblem, "nominal")
    xs_r, _ = initial_guess(desc, wproblem, "rollout")
    rng = np.random.default_rng(seed)
    nv = robot.model.nv
    state = wproblem.state
    xs_p = []
    for x in xs_n:
        dx = np.concatenate([0.05 * rng.standard_normal(nv), 0.5 * rng.standard_normal(nv)])
        xs_p.append(state.integrate(x, dx))
    lim = np.array(desc["torque_bounds"]["upper"], float)
    us_p = [u + 0.05 * lim * rng.standard_normal(len(u)) if len(u) else u for u in us]
    out = {"nominal": (xs_n, us), "perturbed": (xs_p, us_p)}
    if all(np.all(np.isfinite(x)) and np.abs(x).max() < 1e6 for x in xs_r):
        out["rollout"] = (xs_r, us)  # RH5's rollout diverges (states of 1e12): left out
    return out


def wbto_values(wproblem, xs, us, derivatives=True) -> list:
    """Per knot (incl. terminal): dict of wbto's quantities at (xs[k], us[k])."""
    out = []
    for k, st in enumerate(wproblem.stages):
        d = st.create_data()
        st.calc(d, xs[k], us[k])
        v = {"xnext": d.xnext.copy(), "cost": np.array([d.cost]), "g": np.array(d.g, float)}
        if derivatives:
            st.calc_diff(d, xs[k], us[k])
            v.update(Fx=d.Fx.copy(), Fu=d.Fu.copy(), Lx=d.Lx.copy(), Lu=d.Lu.copy(),
                     Lxx=d.Lxx.copy(), Luu=d.Luu.copy(), Lxu=d.Lxu.copy(),
                     Gx=np.array(d.Gx, float), Gu=np.array(d.Gu, float))
        out.append(v)
    term = wproblem.terminal
    d = term.create_data()
    term.calc(d, xs[-1])
    v = {"cost": np.array([d.cost]), "g": np.array(d.g, float)}
    if derivatives:
        term.calc_diff(d, xs[-1])
        v.update(Lx=d.Lx.copy(), Lxx=d.Lxx.copy(), Gx=np.array(d.Gx, float))
    out.append(v)
    return out


def croc_values(cproblem, rowmaps, state, xs, us, derivatives=True) -> list:
    """Per knot: Crocoddyl's quantities, constraint rows mapped to wbto's order and sign;
    ``xnext`` as wbto's state (the tangent difference is taken in :func:`compare`)."""
    out = []
    models = list(cproblem.runningModels) + [cproblem.terminalModel]
    for k, m in enumerate(models):
        d = m.createData()
        terminal = k == len(models) - 1
        x = xs[k]
        if terminal:
            m.calc(d, x)
        else:
            m.calc(d, x, us[k])
        rm = rowmaps[k]
        idx, sgn = np.array(rm["index"], int), np.array(rm["sign"], float)
        g = np.array(d.g, float).reshape(-1)
        v = {"cost": np.array([d.cost]), "g": sgn * g[idx] if idx.size else np.zeros(0),
             "g_croc_all": g}
        if not terminal:
            v["xnext"] = np.array(d.xnext, float)
        if derivatives:
            if terminal:
                m.calcDiff(d, x)
            else:
                m.calcDiff(d, x, us[k])
            Gx = np.array(d.Gx, float).reshape(-1, state.ndx)
            v.update(Lx=np.array(d.Lx), Lxx=np.array(d.Lxx),
                     Gx=sgn[:, None] * Gx[idx] if idx.size else np.zeros((0, state.ndx)))
            if not terminal:
                nu = m.nu
                Gu = (np.array(d.Gu, float).reshape(-1, nu) if nu
                      else np.zeros((g.size, 0)))
                shape = lambda arr, *n: (np.array(arr, float).reshape(*n) if nu
                                         else np.zeros(n))
                v.update(Fx=np.array(d.Fx), Fu=shape(d.Fu, state.ndx, nu),
                         Lu=shape(d.Lu, nu), Luu=shape(d.Luu, nu, nu),
                         Lxu=shape(d.Lxu, state.ndx, nu),
                         Gu=sgn[:, None] * Gu[idx] if idx.size else np.zeros((0, nu)))
        out.append(v)
    return out


def compare(a_list, b_list, state) -> dict:
    """{quantity: (max abs diff, max relative diff, knot of the max relative)} of b against a."""
    res = {}
    for k, (a, b) in enumerate(zip(a_list, b_list)):
        for q in QUANTITIES:
            if q not in a or q not in b:
                continue
            va, vb = np.asarray(a[q], float), np.asarray(b[q], float)
            if va.shape != vb.shape:
                if va.size == 0 and vb.size == 0:
                    continue
                raise AssertionError(f"knot {k} {q}: shapes {va.shape} != {vb.shape}")
            if va.size == 0:
                continue
            if q == "xnext":
                diff = np.abs(state.difference(va, vb))
                scale = max(np.abs(va[state.nq:]).max(), np.abs(va[:state.nq]).max(), 1.0)
            else:
                diff = np.abs(vb - va)
                scale = max(np.abs(va).max(), 1.0)
            ab, rel = float(diff.max()), float(diff.max() / scale)
            old = res.get(q, (0.0, 0.0, -1))
            res[q] = (max(old[0], ab), max(old[1], rel), k if rel > old[1] else old[2])
    return res


def dump_key(robot, exp, mode, traj):
    return f"{robot}/{exp}/{mode}/{traj}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", nargs="*", help="robot/experiment (default: Talos jumps, RH5 "
                    "jumps when WBTO_RH5_DIR is set)")
    ap.add_argument("--modes", nargs="*", default=["constrained", "penalty"])
    ap.add_argument("--no-derivatives", action="store_true")
    ap.add_argument("--tolerance", type=float, default=1e-10)
    ap.add_argument("--json", help="write the table of differences here")
    ap.add_argument("--dump-wbto", help="(project venv) write wbto's values to this npz and stop")
    ap.add_argument("--compare-wbto", help="(peer venv) also compare with wbto's values of "
                    "--dump-wbto (pin of the project venv)")
    a = ap.parse_args(argv)
    from wbto.problems import build_problem
    from wbto.robots import load_robot
    import pinocchio as pin

    probs = ([tuple(p.split("/")) for p in a.problems] if a.problems
             else problems(bool(os.environ.get("WBTO_RH5_DIR"))))
    deriv = not a.no_derivatives
    dumped = {}
    other = dict(np.load(a.compare_wbto, allow_pickle=True)) if a.compare_wbto else None
    report, worst = [], 0.0
    for robot_name, exp in probs:
        desc = describe(robot_name, exp)
        robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
        for mode in a.modes:
            kw = ({"roles": ("cost",), "constraint_roles": ("penalty",)} if mode == "constrained"
                  else {"roles": ("cost", "penalty")})
            wproblem = build_problem(desc, robot, **kw)
            trajs = trajectories(desc, wproblem, robot)
            if a.dump_wbto:
                for tname, (xs, us) in trajs.items():
                    vals = wbto_values(wproblem, xs, us, deriv)
                    dumped[dump_key(robot_name, exp, mode, tname)] = np.array(
                        [{"xs": xs, "us": us, "values": vals}], dtype=object)
                print(f"[check] {robot_name}/{exp} {mode}: wbto values of {list(trajs)} "
                      f"(pin {pin.__version__})", flush=True)
                continue
            import croc_problem
            cproblem, _, rowmaps = croc_problem.build(desc, mode, robot)
            for tname, (xs, us) in trajs.items():
                wv = wbto_values(wproblem, xs, us, deriv)
                cv = croc_values(cproblem, rowmaps, wproblem.state, xs, us, deriv)
                comps = {"crocoddyl vs wbto": compare(wv, cv, wproblem.state)}
                key = dump_key(robot_name, exp, mode, tname)
                if other is not None and key in other:
                    ref = other[key][0]
                    # the same (x, u) as the dump (the perturbations are seeded; the rollout
                    # may differ at round-off between the pin versions: use the dumped one)
                    rxs, rus = list(ref["xs"]), list(ref["us"])
                    wv2 = wbto_values(wproblem, rxs, rus, deriv)
                    cv2 = croc_values(cproblem, rowmaps, wproblem.state, rxs, rus, deriv)
                    comps[f"wbto pin {pin.__version__} vs wbto project venv"] = compare(
                        ref["values"], wv2, wproblem.state)
                    comps["crocoddyl vs wbto project venv"] = compare(ref["values"], cv2,
                                                                      wproblem.state)
                for label, c in comps.items():
                    rel = max(v[1] for v in c.values())
                    kink = mode == "penalty" and tname == "nominal"
                    if kink:  # see KINK: the Hessians are not compared against the tolerance
                        rel_t = max(v[1] for q, v in c.items() if q not in HESSIANS)
                    else:
                        rel_t = rel
                    if label == "crocoddyl vs wbto":
                        worst = max(worst, rel_t)
                    report.append({"robot": robot_name, "experiment": exp, "mode": mode,
                                   "trajectory": tname, "comparison": label,
                                   "max_relative": rel,
                                   "per_quantity": {q: {"abs": v[0], "rel": v[1], "knot": v[2]}
                                                    for q, v in c.items()}})
                    line = ", ".join(f"{q} {v[1]:.1e}" for q, v in c.items())
                    print(f"[check] {robot_name}/{exp} {mode:11s} {tname:9s} {label}: "
                          f"max rel {rel:.1e} ({line})", flush=True)
    if a.dump_wbto:
        np.savez(a.dump_wbto, **dumped)
        print(f"[check] wrote {a.dump_wbto}")
        return 0
    if a.json:
        Path(a.json).write_text(json.dumps({"tolerance": a.tolerance, "worst": worst,
                                            "rows": report}, indent=1))
    ok = worst <= a.tolerance
    print(f"[check] largest relative difference Crocoddyl vs wbto: {worst:.2e} "
          f"({'OK' if ok else 'ABOVE'} tolerance {a.tolerance:g})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.path.insert(0, str(HERE))
    sys.exit(main())
