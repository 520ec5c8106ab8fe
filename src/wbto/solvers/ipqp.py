"""The whole-horizon QP of an SQP iteration, solved by a primal-dual interior point whose Newton
systems are Riccati recursions (issue 27; the structure-exploiting interior point of HPIPM and
FATROP, on wbto's own problem).

The QP over ``N`` knots, in the tangent steps ``dx_k`` (ndx), ``du_k`` (nu_k) and one elastic
slack ``s_k`` (p_k) per constraint row:

    min   sum_k 0.5 [dx; du]' [[Q, S], [S', R]] [dx; du] + q'dx + r'du + nu_k's_k
          + 0.5 dx_N' Q_N dx_N + q_N'dx_N + nu_N's_N
    s.t.  dx_0 = 0,  dx_{k+1} = A_k dx_k + B_k du_k + c_k
          lo_k - s_k <= Gx_k dx_k + Gu_k du_k <= hi_k + s_k,   s_k >= 0
          du_lo_k <= du_k <= du_hi_k                           (hard: the torque box)

A row with an infinite price ``nu`` is hard (no slack). With finite prices this is the l1
elastic QP of Sl1QP (Fletcher): always feasible when the box is, and its slacks measure how far
the linearised rows are from being met. An equality row has ``lo = hi``.

Each interior-point iteration (Mehrotra predictor-corrector) eliminates the inequality slacks
and duals, and per row the elastic slack, which leaves a diagonal weight and a gradient per row;
the Newton step is then the LQ problem of the knots with ``Q += G' W G`` and is solved by one
Riccati factorisation and two back-substitutions (predictor and corrector).

Everything is (N+1)-knot lists of NumPy arrays: this is the readable reference.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class LQKnot:
    """One knot of the QP. Running knots have ``B`` (ndx_next, nu); the terminal knot has
    ``nu = 0`` and no dynamics (``A``, ``B``, ``c`` None). Rows: ``G_x`` (p, ndx), ``G_u``
    (p, nu), ``lo``/``hi`` (p,) (``-inf``/``inf`` where open), ``price`` (p,) the l1 price of
    the row's slack (``inf``: hard row). ``du_lo``/``du_hi`` (nu,) the control box."""

    Q: np.ndarray
    q: np.ndarray
    R: np.ndarray
    S: np.ndarray
    r: np.ndarray
    A: np.ndarray | None
    B: np.ndarray | None
    c: np.ndarray | None
    G_x: np.ndarray
    G_u: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    price: np.ndarray
    du_lo: np.ndarray
    du_hi: np.ndarray
    # (p,) or None: a quadratic price of the elastic slacks, 0.5 * price2 * s^2 (with price 0:
    # the squared violation of the linearised rows; only on finite-price rows)
    price2: np.ndarray | None = None

    @property
    def nu(self) -> int:
        return self.R.shape[0]

    @property
    def p(self) -> int:
        return self.lo.shape[0]


@dataclass
class IPSettings:
    # primal, dual (relative to the largest gradient entry or price, at least 1) and
    # complementarity (mean t z, relative to the same scale)
    tolerance: float = 1e-9
    max_iterations: int = 100
    boundary: float = 0.995  # fraction to the boundary
    regularisation: float = 1e-9  # added to the slack block and to Quu (x100 while singular)
    big: float = 1e20  # bounds beyond this are open
    # status "stalled": the largest scaled residual (primal, dual / scale, complementarity /
    # scale) has not halved for stall_iterations and is below stall_tolerance (measured on
    # ill-conditioned robot QPs, docs/solver.md: they stop improving at a relative dual
    # residual of 5e-8 and ran to max_iterations)
    stall_iterations: int = 10
    stall_tolerance: float = 1e-6


@dataclass
class IPResult:
    status: str  # solved | stalled | max_iterations | failed
    dx: list
    du: list
    s: list
    z_row: list  # (p,) signed row multipliers: z_lo - z_hi (>= 0 pushes the row up)
    z_box: list  # (nu,) signed box multipliers: z_lo - z_hi
    costate: list  # (ndx,) lambda_k of the dynamics (lambda_0 included)
    K: list  # (nu, ndx) feedback gains of the last factorisation
    iterations: int
    objective: float
    elastic: float  # sum_k price_k's_k over the finite-price rows
    slack_sum: float  # sum of the elastic slacks
    residuals: dict = field(default_factory=dict)


class _Ineq:
    """The inequalities of one knot, each ``value >= 0`` with slack ``t`` and dual ``z``:
    ``L = a + s - lo``, ``U = hi - a + s`` (row bounds, ``s`` = 0 for hard rows), ``S = s``
    (elastic rows), ``BL = du - du_lo``, ``BU = du_hi - du`` (box); masks select finite
    bounds."""

    def __init__(self, kn: LQKnot, big: float):
        self.mL = np.isfinite(kn.lo) & (kn.lo > -big)
        self.mU = np.isfinite(kn.hi) & (kn.hi < big)
        self.el = np.isfinite(kn.price)
        self.mBL = np.isfinite(kn.du_lo) & (kn.du_lo > -big)
        self.mBU = np.isfinite(kn.du_hi) & (kn.du_hi < big)
        self.lo = np.where(self.mL, kn.lo, 0.0)
        self.hi = np.where(self.mU, kn.hi, 0.0)
        self.blo = np.where(self.mBL, kn.du_lo, 0.0)
        self.bhi = np.where(self.mBU, kn.du_hi, 0.0)
        self.price = np.where(self.el, kn.price, 0.0)
        p2 = np.zeros(kn.lo.shape) if kn.price2 is None else np.asarray(kn.price2, float)
        self.price2 = np.where(self.el, p2, 0.0)

    def values(self, a, s, du):
        se = np.where(self.el, s, 0.0)
        return dict(L=a + se - self.lo, U=self.hi - a + se, S=se, BL=du - self.blo,
                    BU=self.bhi - du)

    def masks(self):
        return dict(L=self.mL, U=self.mU, S=self.el, BL=self.mBL, BU=self.mBU)


def riccati_factor(knots, H, reg):
    """Backward matrices of the LQ problem with stage Hessians ``H[k] = (Qxx, Qxu, Quu)``:
    returns (P, K, Quu_factors, Qux) per knot."""
    N = len(knots) - 1
    P = [None] * (N + 1)
    K = [None] * N
    L = [None] * N
    Qux_all = [None] * N
    P[N] = H[N][0]
    for k in range(N - 1, -1, -1):
        kn = knots[k]
        Qxx, Qxu, Quu0 = H[k]
        PA = P[k + 1] @ kn.A
        Qxx = Qxx + kn.A.T @ PA
        Qux = Qxu.T + kn.B.T @ PA
        Quu = Quu0 + kn.B.T @ P[k + 1] @ kn.B
        if kn.nu:
            Quu = 0.5 * (Quu + Quu.T) + reg * np.eye(kn.nu)
            L[k] = np.linalg.cholesky(Quu)
            K[k] = -_chol_solve(L[k], Qux)
            Pk = Qxx + Qux.T @ K[k]
        else:
            K[k] = np.zeros((0, kn.A.shape[1]))
            Pk = Qxx
        P[k] = 0.5 * (Pk + Pk.T)
        if not np.all(np.isfinite(P[k])):
            raise np.linalg.LinAlgError("non-finite Riccati matrix")
        Qux_all[k] = Qux
    return P, K, L, Qux_all


def _chol_solve(L, b):
    y = np.linalg.solve(L, b)
    return np.linalg.solve(L.T, y)


def riccati_solve(knots, fac, gx, gu, e):
    """Forward solution of the LQ problem with gradients ``gx[k]``, ``gu[k]`` and dynamics
    offsets ``e[k]`` (dx_{k+1} = A dx + B du + e): (dx, du, costates)."""
    P, K, L, Qux = fac
    N = len(knots) - 1
    p = [None] * (N + 1)
    kff = [None] * N
    p[N] = gx[N]
    for k in range(N - 1, -1, -1):
        kn = knots[k]
        v = p[k + 1] + P[k + 1] @ e[k]
        qx = gx[k] + kn.A.T @ v
        if kn.nu:
            qu = gu[k] + kn.B.T @ v
            kff[k] = -_chol_solve(L[k], qu)
            p[k] = qx + Qux[k].T @ kff[k]
        else:
            kff[k] = np.zeros(0)
            p[k] = qx
    dx = [np.zeros_like(gx[0])]
    du = []
    for k in range(N):
        kn = knots[k]
        du.append(K[k] @ dx[k] + kff[k])
        dx.append(kn.A @ dx[k] + kn.B @ du[k] + e[k])
    lam = [P[k] @ dx[k] + p[k] for k in range(N + 1)]
    return dx, du, lam


def invalid_data(knots: list) -> str | None:
    """Why the data of ``knots`` cannot make a QP (None: they can): a non-finite entry of a
    Hessian, gradient, dynamics or row Jacobian, a NaN bound, a lower bound at +inf or an upper
    one at -inf. (A rollout that diverged gave such rows to the second-order correction of
    the SQP; the compiled interior point then retried its factorisation for ever.)"""
    for k, kn in enumerate(knots):
        for name in ("Q", "q", "R", "S", "r", "A", "B", "c", "G_x", "G_u"):
            v = getattr(kn, name)
            if v is not None and not np.all(np.isfinite(v)):
                return f"QP knot {k}: {name} has a non-finite entry"
        for name in ("lo", "hi", "du_lo", "du_hi"):
            if np.any(np.isnan(getattr(kn, name))):
                return f"QP knot {k}: {name} has a NaN"
        if np.any(np.asarray(kn.lo) == np.inf) or np.any(np.asarray(kn.hi) == -np.inf) or \
                np.any(np.asarray(kn.du_lo) == np.inf) or np.any(np.asarray(kn.du_hi) == -np.inf):
            return f"QP knot {k}: a lower bound at +inf or an upper bound at -inf"
    return None


def failed_result(knots: list, reason: str) -> IPResult:
    """The :class:`IPResult` of a QP that was not solved (status ``failed``, zero steps)."""
    N = len(knots) - 1
    zeros = [np.zeros(kn.Q.shape[0]) for kn in knots]
    return IPResult(status="failed", dx=zeros, du=[np.zeros(kn.nu) for kn in knots[:N]]
                    + [np.zeros(0)], s=[np.zeros(np.size(kn.lo)) for kn in knots],
                    z_row=[np.zeros(np.size(kn.lo)) for kn in knots],
                    z_box=[np.zeros(kn.nu) for kn in knots[:N]], costate=list(zeros),
                    K=[np.zeros((kn.nu, kn.Q.shape[0])) for kn in knots[:N]], iterations=0,
                    objective=float("nan"), elastic=float("nan"), slack_sum=float("nan"),
                    residuals={"reason": reason})


def solve_lq_qp(knots: list, settings: IPSettings | None = None) -> IPResult:
    """Solve the whole-horizon QP of ``knots`` (N running + 1 terminal); status ``failed`` at
    once when their data cannot make one (:func:`invalid_data`)."""
    st = settings or IPSettings()
    reason = invalid_data(knots)
    if reason:
        return failed_result(knots, reason)
    N = len(knots) - 1
    ineq = [_Ineq(kn, st.big) for kn in knots]
    ndx = [kn.Q.shape[0] for kn in knots]
    # start: the rollout of du = 0 (clipped into the box), slacks above the violation
    du = [np.clip(np.zeros(kn.nu), np.where(iq.mBL, iq.blo, -np.inf),
                  np.where(iq.mBU, iq.bhi, np.inf)) for kn, iq in zip(knots[:N], ineq[:N])]
    du.append(np.zeros(0))
    dx = [np.zeros(ndx[0])]
    for k in range(N):
        kn = knots[k]
        dx.append(kn.A @ dx[k] + kn.B @ du[k] + kn.c)
    a = [kn.G_x @ dx[k] + kn.G_u @ du[k] for k, kn in enumerate(knots)]
    s = []
    for k, iq in enumerate(ineq):
        excess = np.maximum(np.where(iq.mL, iq.lo - a[k], 0.0),
                            np.where(iq.mU, a[k] - iq.hi, 0.0))
        s.append(np.where(iq.el, np.maximum(excess, 0.0) + 1.0, 0.0))
    t, z = [], []
    for k, iq in enumerate(ineq):
        vals = iq.values(a[k], s[k], du[k])
        masks = iq.masks()
        t.append({n: np.where(masks[n], np.maximum(vals[n], 1.0), 1.0) for n in vals})
        z.append({n: np.where(masks[n], 1.0, 0.0) for n in vals})
    for k, iq in enumerate(ineq):  # the duals of an elastic row sum to its price at the optimum
        cap = np.where(iq.el, (iq.price + iq.price2 * s[k]) / 3.0, 1.0)
        for n in ("L", "U", "S"):
            z[k][n] = np.where(z[k][n] > 0, np.minimum(1.0, np.maximum(cap, 1e-8)), 0.0)
    e_zero = [np.zeros(ndx[k + 1]) for k in range(N)]
    scale = max([1.0] + [float(np.max(np.abs(v), initial=0.0)) for kn in knots
                         for v in (kn.q, kn.r)])
    price_scale = max([1.0] + [float(np.max(iq.price + iq.price2, initial=0.0)) for iq in ineq])
    status = "max_iterations"
    residuals = {}
    fac = None
    it = 0
    ref, ref_it = np.inf, 0  # the scaled residual at its last halving, and that iteration
    for it in range(1, st.max_iterations + 1):
        # residuals of the current point
        a = [kn.G_x @ dx[k] + kn.G_u @ du[k] for k, kn in enumerate(knots)]
        rp, nm, mu_sum = [], 0, 0.0
        for k, iq in enumerate(ineq):
            vals = iq.values(a[k], s[k], du[k])
            masks = iq.masks()
            rp.append({n: np.where(masks[n], vals[n] - t[k][n], 0.0) for n in vals})
            for n in vals:
                nm += int(masks[n].sum())
                mu_sum += float(np.sum(np.where(masks[n], t[k][n] * z[k][n], 0.0)))
        mu = mu_sum / max(nm, 1)
        rd_x, rd_u, rd_s = _dual_residual(knots, ineq, dx, du, z, s)
        lam = _adjoint(knots, rd_x)
        ru = [rd_u[k] + knots[k].B.T @ lam[k + 1] for k in range(N)]
        r_primal = max([0.0] + [float(np.max(np.abs(rp[k][n]))) for k in range(N + 1)
                                for n in rp[k] if rp[k][n].size])
        r_dual = max([0.0] + [float(np.max(np.abs(v))) for v in ru if v.size])
        r_dual_s = max([0.0] + [float(np.max(np.abs(v))) for v in rd_s if v.size])
        residuals = dict(primal=r_primal, dual=r_dual, dual_slack=r_dual_s, complementarity=mu,
                         scale=scale)
        if r_primal < st.tolerance and r_dual < st.tolerance * scale \
                and r_dual_s < st.tolerance * price_scale and mu < st.tolerance * scale:
            status = "solved"
            it -= 1
            break
        r_scaled = max(r_primal, r_dual / scale, r_dual_s / price_scale, mu / scale)
        if r_scaled < 0.5 * ref:
            ref, ref_it = r_scaled, it
        elif it - ref_it >= st.stall_iterations and r_scaled <= st.stall_tolerance:
            status = "stalled"
            it -= 1
            break
        # Newton matrices: condensed row weights per knot
        sig = [{n: np.where(ineq[k].masks()[n], z[k][n] / t[k][n], 0.0) for n in z[k]}
               for k in range(N + 1)]
        H, w, Wss, Was = [], [], [], []
        for k, kn in enumerate(knots):
            sg = sig[k]
            waa = sg["L"] + sg["U"]
            was = np.where(ineq[k].el, sg["L"] - sg["U"], 0.0)
            wss = np.where(ineq[k].el, sg["L"] + sg["U"] + sg["S"] + ineq[k].price2,
                           1.0) + st.regularisation
            weff = waa - was * was / wss
            w.append(weff)
            Wss.append(wss)
            Was.append(was)
            Qxx = kn.Q + kn.G_x.T @ (weff[:, None] * kn.G_x)
            if k < N:
                Qxu = kn.S + kn.G_x.T @ (weff[:, None] * kn.G_u)
                Quu = kn.R + kn.G_u.T @ (weff[:, None] * kn.G_u) + np.diag(sg["BL"] + sg["BU"])
            else:
                Qxu, Quu = np.zeros((ndx[k], 0)), np.zeros((0, 0))
            H.append((Qxx, Qxu, Quu))
        # near the solution z / t spans 1e-16 .. 1e16: on a failed factorisation retry with
        # 100x the regularisation, relative to the largest Hessian entry after the first
        hmax = max([1.0] + [float(np.max(np.abs(np.diag(h[2])), initial=0.0)) for h in H])
        fac, reg = None, st.regularisation
        if not np.isfinite(hmax):  # a non-finite Hessian: no regularisation helps (and the
            status = "failed"      # retries below would never end, reg <= inf for ever)
            break
        while fac is None and reg <= 1e-4 * hmax:
            try:
                fac = riccati_factor(knots, H, reg)
            except np.linalg.LinAlgError:
                reg = 100.0 * max(reg, st.regularisation * hmax)
        if fac is None:
            status = "failed"
            break

        def direction(rc):
            gx, gu, ga_all, gs_all = [], [], [], []
            for k, kn in enumerate(knots):
                iq, tk, zk = ineq[k], t[k], z[k]
                phi = {n: np.where(iq.masks()[n], (rc[k][n] + zk[n] * rp[k][n]) / tk[n], 0.0)
                       for n in zk}
                ga = -(zk["L"] - zk["U"]) + phi["L"] - phi["U"]
                gs = np.where(iq.el, iq.price + iq.price2 * s[k] - zk["L"] - zk["U"] - zk["S"]
                              + phi["L"] + phi["U"] + phi["S"], 0.0)
                gred = ga - Was[k] * gs / Wss[k]
                g_dx = kn.Q @ dx[k] + kn.q + kn.G_x.T @ gred
                if k < N:
                    g_dx = g_dx + kn.S @ du[k]
                    g_du = (kn.R @ du[k] + kn.S.T @ dx[k] + kn.r + kn.G_u.T @ gred
                            - (zk["BL"] - zk["BU"]) + phi["BL"] - phi["BU"])
                else:
                    g_du = np.zeros(0)
                gx.append(g_dx)
                gu.append(g_du)
                ga_all.append(ga)
                gs_all.append(gs)
            Dx, Du, _ = riccati_solve(knots, fac, gx, gu, e_zero)
            Du.append(np.zeros(0))
            Ds, Dt, Dz = [], [], []
            for k, kn in enumerate(knots):
                iq = ineq[k]
                Da = kn.G_x @ Dx[k] + kn.G_u @ Du[k]
                dsk = np.where(iq.el, -(Was[k] * Da + gs_all[k]) / Wss[k], 0.0)
                lin = dict(L=Da + dsk, U=-Da + dsk, S=dsk, BL=Du[k], BU=-Du[k])
                m = iq.masks()
                dtk = {n: np.where(m[n], lin[n] + rp[k][n], 0.0) for n in lin}
                dzk = {n: np.where(m[n], -(rc[k][n] + z[k][n] * dtk[n]) / t[k][n], 0.0)
                       for n in lin}
                Ds.append(dsk)
                Dt.append(dtk)
                Dz.append(dzk)
            return Dx, Du, Ds, Dt, Dz

        rc_aff = [{n: t[k][n] * z[k][n] for n in z[k]} for k in range(N + 1)]
        Dx, Du, Ds, Dt, Dz = direction(rc_aff)
        ap = _step_to_boundary(t, Dt, 1.0)
        ad = _step_to_boundary(z, Dz, 1.0)
        mu_aff_sum = 0.0
        for k in range(N + 1):
            m = ineq[k].masks()
            for n in z[k]:
                mu_aff_sum += float(np.sum(np.where(
                    m[n], (t[k][n] + ap * Dt[k][n]) * (z[k][n] + ad * Dz[k][n]), 0.0)))
        mu_aff = mu_aff_sum / max(nm, 1)
        sigma = min(1.0, (mu_aff / max(mu, 1e-300)) ** 3)
        # the centring target stays above a tenth of the tolerance: no weights beyond need
        target = max(sigma * mu, 0.1 * st.tolerance * scale)
        rc = [{n: t[k][n] * z[k][n] + Dt[k][n] * Dz[k][n] - target for n in z[k]}
              for k in range(N + 1)]
        Dx, Du, Ds, Dt, Dz = direction(rc)
        ap = _step_to_boundary(t, Dt, st.boundary)
        ad = _step_to_boundary(z, Dz, st.boundary)
        for k in range(N + 1):
            dx[k] = dx[k] + ap * Dx[k]
            du[k] = du[k] + ap * Du[k]
            s[k] = s[k] + ap * Ds[k]
            m = ineq[k].masks()
            for n in z[k]:
                t[k][n] = np.where(m[n], t[k][n] + ap * Dt[k][n], 1.0)
                z[k][n] = np.where(m[n], z[k][n] + ad * Dz[k][n], 0.0)
        if not all(np.all(np.isfinite(v)) for v in dx + du + s):
            status = "failed"  # diverged (e.g. contradictory hard rows)
            break
    # result
    rd_x, rd_u, rd_s = _dual_residual(knots, ineq, dx, du, z, s)
    lam = _adjoint(knots, rd_x)
    obj, elastic, ssum = 0.0, 0.0, 0.0
    for k, kn in enumerate(knots):
        obj += 0.5 * dx[k] @ kn.Q @ dx[k] + kn.q @ dx[k]
        if k < N:
            obj += 0.5 * du[k] @ kn.R @ du[k] + dx[k] @ kn.S @ du[k] + kn.r @ du[k]
        el = ineq[k].el
        elastic += float(np.sum(np.where(el, ineq[k].price * s[k]
                                         + 0.5 * ineq[k].price2 * s[k] ** 2, 0.0)))
        ssum += float(np.sum(np.where(el, s[k], 0.0)))
    K = fac[1] if fac is not None else [np.zeros((kn.nu, ndx[k])) for k, kn in
                                         enumerate(knots[:N])]
    return IPResult(status=status, dx=dx, du=du[:N], s=s,
                    z_row=[z[k]["L"] - z[k]["U"] for k in range(N + 1)],
                    z_box=[z[k]["BL"] - z[k]["BU"] for k in range(N)],
                    costate=lam, K=K, iterations=it, objective=float(obj + elastic),
                    elastic=elastic, slack_sum=ssum, residuals=residuals)


def _dual_residual(knots, ineq, dx, du, z, s):
    """Gradients of the Lagrangian without the dynamics terms: (over dx_k, over du_k, over s_k)."""
    N = len(knots) - 1
    rx, ru, rs = [], [], []
    for k, kn in enumerate(knots):
        zr = z[k]["L"] - z[k]["U"]
        gx = kn.Q @ dx[k] + kn.q - kn.G_x.T @ zr
        if k < N:
            gx = gx + kn.S @ du[k]
            ru.append(kn.R @ du[k] + kn.S.T @ dx[k] + kn.r - kn.G_u.T @ zr
                      - (z[k]["BL"] - z[k]["BU"]))
        rx.append(gx)
        rs.append(np.where(ineq[k].el, ineq[k].price + ineq[k].price2 * s[k] - z[k]["L"]
                           - z[k]["U"] - z[k]["S"], 0.0))
    return rx, ru, rs


def _adjoint(knots, rx):
    """Costates from the stationarity in dx_k: ``lambda_N = rx_N``,
    ``lambda_k = rx_k + A_k' lambda_{k+1}``."""
    N = len(knots) - 1
    lam = [None] * (N + 1)
    lam[N] = rx[N]
    for k in range(N - 1, -1, -1):
        lam[k] = rx[k] + knots[k].A.T @ lam[k + 1]
    return lam


def _step_to_boundary(v, dv, tau) -> float:
    """Largest alpha <= 1 with ``v + alpha dv >= (1 - tau) v`` for every entry."""
    alpha = 1.0
    for vk, dk in zip(v, dv):
        for n in vk:
            neg = dk[n] < 0
            if np.any(neg):
                alpha = min(alpha, float(np.min(-tau * vk[n][neg] / dk[n][neg])))
    return alpha
