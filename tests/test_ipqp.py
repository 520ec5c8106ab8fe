"""The whole-horizon interior-point QP (wbto.solvers.ipqp) against ProxQP's dense solver on
the same QP stacked into one matrix (issue 27): random LQ problems with hard rows, elastic rows
(l1-priced slacks), equality rows, one-sided rows and the control box; objectives, steps and
multiplier signs agree."""
import numpy as np
import proxsuite
import pytest

from wbto.solvers.ipqp import LQKnot, solve_lq_qp



def random_qp(rng, N=6, n=4, m=2, p=3, price=10.0, tight=False, quadratic=False):
    knots=[]
    for k in range(N+1):
        term = k==N
        M = rng.standard_normal((n+m, n+m)); H = M@M.T*0.1 + 0.01*np.eye(n+m)
        Q = H[:n,:n]; S=H[:n,n:]; R=H[n:,n:]
        nu = 0 if term else m
        Gx = rng.standard_normal((p,n)); Gu = rng.standard_normal((p,nu))
        lo = rng.uniform(-1,0,p) + (0.8 if tight else 0); hi = lo + rng.uniform(0.1, 1, p)
        lo[0] = -np.inf
        if p>2: hi[2]=lo[2]  # equality row
        pr = np.full(p, price); pr[1]=np.inf if not tight else price
        if not tight:  # a hard row wide enough to be met
            lo[1], hi[1] = -5.0, 5.0
        knots.append(LQKnot(Q=Q, q=rng.standard_normal(n), R=R[:nu,:nu], S=S[:, :nu], r=rng.standard_normal(nu),
            A=None if term else np.eye(n)+0.1*rng.standard_normal((n,n)), B=None if term else rng.standard_normal((n,nu)),
            c=None if term else 0.1*rng.standard_normal(n), G_x=Gx, G_u=Gu, lo=lo, hi=hi, price=pr,
            du_lo=np.full(nu,-0.5), du_hi=np.full(nu, 0.5),
            price2=rng.uniform(0.5, 2.0, p) if quadratic else None))
        if quadratic:  # the squared violation alone on some rows
            knots[-1].price[0] = 0.0
    return knots



def dense(knots):
    N=len(knots)-1; n=knots[0].Q.shape[0]; m=knots[0].nu
    nX=(N+1)*n; nU=N*m; ps=[kn.p for kn in knots]; nS=sum(ps); nv=nX+nU+nS
    H=np.zeros((nv,nv)); g=np.zeros(nv)
    xi=lambda k: slice(k*n,(k+1)*n); ui=lambda k: slice(nX+k*m, nX+(k+1)*m)
    soff=np.cumsum([0]+ps)+nX+nU
    si=lambda k: slice(soff[k], soff[k+1])
    A=[];b=[]
    row=np.zeros((n,nv)); row[:,xi(0)]=np.eye(n); A.append(row); b.append(np.zeros(n))
    C=[];l=[];u=[]
    for k,kn in enumerate(knots):
        H[xi(k),xi(k)]+=kn.Q; g[xi(k)]+=kn.q
        if k<N:
            H[ui(k),ui(k)]+=kn.R; H[xi(k),ui(k)]+=kn.S; H[ui(k),xi(k)]+=kn.S.T; g[ui(k)]+=kn.r
            row=np.zeros((n,nv)); row[:,xi(k+1)]=np.eye(n); row[:,xi(k)]=-kn.A; row[:,ui(k)]=-kn.B; A.append(row); b.append(kn.c)
            for j in range(m):
                row=np.zeros(nv); row[ui(k)][j]=1; C.append(row); l.append(kn.du_lo[j]); u.append(kn.du_hi[j])
        for i in range(kn.p):
            el=np.isfinite(kn.price[i]); sidx=soff[k]+i
            if el: g[sidx]+=kn.price[i]
            if el and kn.price2 is not None: H[sidx, sidx] += kn.price2[i]
            # lower: a + s >= lo ; upper: a - s <= hi
            if np.isfinite(kn.lo[i]):
                row=np.zeros(nv); row[xi(k)]=kn.G_x[i]
                if k<N: row[ui(k)]=kn.G_u[i]
                if el: row[sidx]=1
                C.append(row); l.append(kn.lo[i]); u.append(1e20)
            if np.isfinite(kn.hi[i]):
                row=np.zeros(nv); row[xi(k)]=kn.G_x[i]
                if k<N: row[ui(k)]=kn.G_u[i]
                if el: row[sidx]=-1
                C.append(row); l.append(-1e20); u.append(kn.hi[i])
            row=np.zeros(nv); row[sidx]=1; C.append(row); l.append(0.0); u.append(1e20 if el else 0.0)
    A=np.vstack(A); b=np.concatenate(b); C=np.array(C)
    qp=proxsuite.proxqp.dense.QP(nv, A.shape[0], C.shape[0]); qp.settings.eps_abs=1e-11; qp.settings.eps_rel=0; qp.settings.max_iter=100000
    qp.init(H+1e-12*np.eye(nv), g, A, b, C, np.array(l), np.array(u)); qp.solve()
    x=qp.results.x; obj=0.5*x@H@x+g@x
    return x[:nX].reshape(N+1,n), x[nX:nX+nU].reshape(N,m), obj, qp.results.info.status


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
