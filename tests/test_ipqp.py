"""The whole-horizon interior-point QP (wbto.solvers.ipqp) against ProxQP's dense solver on
the same QP stacked into one matrix (issue 27): random LQ problems with hard rows, elastic rows
(l1-priced slacks), equality rows, one-sided rows and the control box; objectives, steps and
multiplier signs agree."""
import numpy as np
import proxsuite
import pytest

from wbto.solvers.ipqp import LQKnot, solve_lq_qp


def random_qp(rng, N=6, n=4, m=2, p=3, price=10.0, tight=False, quadratic=False) -> list:
    """N running knots and a terminal one: convex stage Hessians, random dynamics, p rows per
    knot (row 0 one-sided, row 2 an equality, row 1 hard unless ``tight``), the box |du| <= 0.5;
    ``tight`` shifts the rows so that some cannot be met; ``quadratic`` adds 0.5 price2 s^2 on
    every row and leaves row 0 with the quadratic price alone."""
    knots = []
    for k in range(N + 1):
        terminal = k == N
        nu = 0 if terminal else m
        M = rng.standard_normal((n + m, n + m))
        H = 0.1 * M @ M.T + 0.01 * np.eye(n + m)
        G_x = rng.standard_normal((p, n))
        G_u = rng.standard_normal((p, nu))
        lo = rng.uniform(-1, 0, p) + (0.8 if tight else 0.0)
        hi = lo + rng.uniform(0.1, 1, p)
        lo[0] = -np.inf
        hi[2] = lo[2]
        prices = np.full(p, price)
        if not tight:  # a hard row wide enough to be met
            prices[1] = np.inf
            lo[1], hi[1] = -5.0, 5.0
        q = rng.standard_normal(n)
        r = rng.standard_normal(nu)
        A = None if terminal else np.eye(n) + 0.1 * rng.standard_normal((n, n))
        B = None if terminal else rng.standard_normal((n, nu))
        c = None if terminal else 0.1 * rng.standard_normal(n)
        price2 = rng.uniform(0.5, 2.0, p) if quadratic else None
        if quadratic:
            prices[0] = 0.0
        knots.append(LQKnot(Q=H[:n, :n], q=q, R=H[n:, n:][:nu, :nu], S=H[:n, n:][:, :nu], r=r,
                            A=A, B=B, c=c, G_x=G_x, G_u=G_u, lo=lo, hi=hi, price=prices,
                            du_lo=np.full(nu, -0.5), du_hi=np.full(nu, 0.5), price2=price2))
    return knots


def dense(knots) -> tuple:
    """The same QP stacked into one matrix, solved by ProxQP dense: variables (dx_0..dx_N,
    du_0..du_{N-1}, the slacks of every row); (dx, du, objective, ProxQP's status)."""
    N, n, m = len(knots) - 1, knots[0].Q.shape[0], knots[0].nu
    nX, nU = (N + 1) * n, N * m
    s_off = np.cumsum([0] + [kn.p for kn in knots]) + nX + nU
    nv = int(s_off[-1])
    H, g = np.zeros((nv, nv)), np.zeros(nv)

    def xi(k):
        return slice(k * n, (k + 1) * n)

    def ui(k):
        return slice(nX + k * m, nX + (k + 1) * m)

    A, b = [], []
    first = np.zeros((n, nv))
    first[:, xi(0)] = np.eye(n)
    A.append(first)
    b.append(np.zeros(n))
    C, lower, upper = [], [], []

    def row(k, i=None, s_coef=0.0, s_index=None):
        out = np.zeros(nv)
        if i is not None:
            out[xi(k)] = knots[k].G_x[i]
            if k < N:
                out[ui(k)] = knots[k].G_u[i]
        if s_index is not None:
            out[s_index] = s_coef
        return out

    for k, kn in enumerate(knots):
        H[xi(k), xi(k)] += kn.Q
        g[xi(k)] += kn.q
        if k < N:
            H[ui(k), ui(k)] += kn.R
            H[xi(k), ui(k)] += kn.S
            H[ui(k), xi(k)] += kn.S.T
            g[ui(k)] += kn.r
            dyn = np.zeros((n, nv))
            dyn[:, xi(k + 1)] = np.eye(n)
            dyn[:, xi(k)] = -kn.A
            dyn[:, ui(k)] = -kn.B
            A.append(dyn)
            b.append(kn.c)
            for j in range(m):
                box = np.zeros(nv)
                box[ui(k)][j] = 1.0
                C.append(box)
                lower.append(kn.du_lo[j])
                upper.append(kn.du_hi[j])
        for i in range(kn.p):
            elastic = np.isfinite(kn.price[i])
            si = int(s_off[k] + i)
            if elastic:
                g[si] += kn.price[i]
                if kn.price2 is not None:
                    H[si, si] += kn.price2[i]
            if np.isfinite(kn.lo[i]):  # a + s >= lo
                C.append(row(k, i, 1.0 if elastic else 0.0, si))
                lower.append(kn.lo[i])
                upper.append(1e20)
            if np.isfinite(kn.hi[i]):  # a - s <= hi
                C.append(row(k, i, -1.0 if elastic else 0.0, si))
                lower.append(-1e20)
                upper.append(kn.hi[i])
            C.append(row(k, s_coef=1.0, s_index=si))  # s >= 0 (= 0 on a hard row)
            lower.append(0.0)
            upper.append(1e20 if elastic else 0.0)
    A, b, C = np.vstack(A), np.concatenate(b), np.array(C)
    qp = proxsuite.proxqp.dense.QP(nv, A.shape[0], C.shape[0])
    qp.settings.eps_abs = 1e-11
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 100000
    qp.init(H + 1e-12 * np.eye(nv), g, A, b, C, np.array(lower), np.array(upper))
    qp.solve()
    x = qp.results.x
    return (x[:nX].reshape(N + 1, n), x[nX:nX + nU].reshape(N, m), 0.5 * x @ H @ x + g @ x,
            qp.results.info.status)


@pytest.mark.parametrize("seed", range(6))
def test_interior_point_matches_proxqp(seed):
    rng = np.random.default_rng(seed)
    knots = random_qp(rng, tight=seed % 2 == 1)
    res = solve_lq_qp(knots)
    X, U, obj, status = dense(knots)
    assert status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    assert res.status == "solved", res.residuals
    assert res.iterations < 30
    assert abs(res.objective - obj) < 1e-7 * max(1.0, abs(obj))
    assert np.abs(np.array(res.dx) - X).max() < 1e-7
    assert np.abs(np.array(res.du) - U).max() < 1e-7
    # the box: inside, and its multipliers only where it is active
    for du, zb, kn in zip(res.du, res.z_box, knots):
        assert np.all(du >= kn.du_lo - 1e-9) and np.all(du <= kn.du_hi + 1e-9)
        active = (du < kn.du_lo + 1e-6) | (du > kn.du_hi - 1e-6)
        assert np.all(np.abs(zb[~active]) < 1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_quadratic_slack_prices_match_proxqp(seed):
    """Slacks priced by ``0.5 * price2 * s^2`` (and l1 on top, or alone on a row): the squared
    violation of the restoration phase."""
    knots = random_qp(np.random.default_rng(100 + seed), tight=True, quadratic=True)
    res = solve_lq_qp(knots)
    X, U, obj, status = dense(knots)
    assert status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
    assert res.status == "solved", res.residuals
    assert abs(res.objective - obj) < 1e-7 * max(1.0, abs(obj))
    assert np.abs(np.array(res.du) - U).max() < 1e-6


def test_hard_infeasible_rows_are_not_solved():
    """Two hard rows that contradict each other: no point satisfies them, and the solver does
    not claim one."""
    rng = np.random.default_rng(7)
    knots = random_qp(rng)
    kn = knots[2]
    kn.G_x[1] = kn.G_x[0]
    kn.G_u[1] = kn.G_u[0]
    kn.price[:2] = np.inf
    kn.lo[:2], kn.hi[:2] = [-np.inf, 1.0], [0.0, 2.0]
    res = solve_lq_qp(knots)
    assert res.status != "solved"
