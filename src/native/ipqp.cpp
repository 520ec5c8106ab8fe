// Riccati interior point of the whole-horizon QP: the port of wbto/solvers/ipqp.py.
#include "ipqp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dense_kernels.hpp"

namespace wbto {
namespace {

using Eigen::ArrayXd;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using Mask = Eigen::Array<bool, Eigen::Dynamic, 1>;

constexpr int L = 0, U = 1, S = 2, BL = 3, BU = 4, NSETS = 5;

// the inequalities of one knot (see _Ineq in ipqp.py)
struct Ineq {
  Mask m[NSETS];
  ArrayXd lo, hi, blo, bhi, price, price2;
  Mask el;
  Ineq(const LQKnot& kn, double big) {
    const ArrayXd klo = kn.lo.array(), khi = kn.hi.array();
    m[L] = klo.isFinite() && (klo > -big);
    m[U] = khi.isFinite() && (khi < big);
    el = kn.price.array().isFinite();
    m[S] = el;
    const ArrayXd bl = kn.du_lo.array(), bu = kn.du_hi.array();
    m[BL] = bl.isFinite() && (bl > -big);
    m[BU] = bu.isFinite() && (bu < big);
    lo = m[L].select(klo, 0.0);
    hi = m[U].select(khi, 0.0);
    blo = m[BL].select(bl, 0.0);
    bhi = m[BU].select(bu, 0.0);
    price = el.select(kn.price.array(), 0.0);
    const ArrayXd p2 = kn.price2.size() ? ArrayXd(kn.price2.array()) : ArrayXd::Zero(kn.lo.size());
    price2 = el.select(p2, 0.0);
  }
  // values of the five sets at (a, s, du)
  void values(const ArrayXd& a, const ArrayXd& s, const ArrayXd& du, ArrayXd out[NSETS]) const {
    const ArrayXd se = el.select(s, 0.0);
    out[L] = a + se - lo;
    out[U] = hi - a + se;
    out[S] = se;
    out[BL] = du - blo;
    out[BU] = bhi - du;
  }
};

// The rows of a knot split for G' W G: a row with one nonzero entry (a bound on one state or
// control, most rows of the robot problems: joint positions and velocities) adds w g^2 to one
// diagonal entry; the others (dense) go through the matrix product.
struct KnotRows {
  std::vector<Eigen::Index> one_row, one_col;  // column in (dx, du)
  std::vector<double> one_val;
  std::vector<Eigen::Index> dense;
  MatrixXd G_x, G_u;  // the dense rows
  Eigen::Index p = 0;  // rows in all
  explicit KnotRows(const LQKnot& kn) : p(kn.G_x.rows()) {
    const bool has_u = kn.G_u.rows() == kn.G_x.rows();
    const Eigen::Index nx = kn.G_x.cols(), nu = has_u ? kn.G_u.cols() : 0;
    for (Eigen::Index i = 0; i < kn.G_x.rows(); ++i) {
      Eigen::Index count = 0, col = -1;
      for (Eigen::Index j = 0; j < nx; ++j)
        if (kn.G_x(i, j) != 0.0) ++count, col = j;
      for (Eigen::Index j = 0; j < nu; ++j)
        if (kn.G_u(i, j) != 0.0) ++count, col = nx + j;
      if (count == 1) {
        one_row.push_back(i);
        one_col.push_back(col);
        one_val.push_back(col < nx ? kn.G_x(i, col) : kn.G_u(i, col - nx));
      } else if (count > 1) {
        dense.push_back(i);
      }
    }
    G_x = kn.G_x(dense, Eigen::all);
    G_u = has_u ? MatrixXd(kn.G_u(dense, Eigen::all))
                : MatrixXd::Zero(static_cast<Eigen::Index>(dense.size()), 0);
  }
  // G_x x + G_u u (p)
  VectorXd times(const VectorXd& x, const VectorXd& u) const {
    VectorXd out = VectorXd::Zero(p);
    if (!dense.empty()) {
      VectorXd d = G_x * x;
      if (G_u.cols()) d.noalias() += G_u * u;
      out(dense) = d;
    }
    const Eigen::Index nx = x.size();
    for (size_t j = 0; j < one_row.size(); ++j) {
      const Eigen::Index c = one_col[j];
      out[one_row[j]] = one_val[j] * (c < nx ? x[c] : u[c - nx]);
    }
    return out;
  }
  // gx += G_x' y, gu += G_u' y (gu of size 0 at a knot without controls)
  void add_transpose(const VectorXd& y, VectorXd& gx, VectorXd& gu) const {
    if (!dense.empty()) {
      const VectorXd yd = y(dense);
      gx.noalias() += G_x.transpose() * yd;
      if (G_u.cols() && gu.size()) gu.noalias() += G_u.transpose() * yd;
    }
    const Eigen::Index nx = gx.size();
    for (size_t j = 0; j < one_row.size(); ++j) {
      const Eigen::Index c = one_col[j];
      const double v = one_val[j] * y[one_row[j]];
      if (c < nx)
        gx[c] += v;
      else if (gu.size())
        gu[c - nx] += v;
    }
  }
};

struct Sets {
  ArrayXd v[NSETS];
};

struct Factor {
  std::vector<MatrixXd> P, K, Qux;
  std::vector<Eigen::LLT<MatrixXd>> llt;
  MatrixXd qxx, quu, work;  // work buffers of one knot
};

// The Riccati factorisation of the LQ problem with Hessians (Qxx, Qxu, Quu) and dynamics (A,
// B): P_N = Qxx_N; Qxx + A' P A, Qux = Qxu' + B' P A, Quu = Quu + B' P B + reg I,
// K = -Quu^-1 Qux, P = sym(Qxx + Qux' K). The products of a knot with a square A are the dense
// kernels of the backward pass (dense_kernels.hpp: AVX2 + FMA where the CPU has them), the
// same products as the NumPy reference's in another rounding order.
bool riccati_factor(const std::vector<LQKnot>& knots, const std::vector<MatrixXd>& Qxx,
                    const std::vector<MatrixXd>& Qxu, const std::vector<MatrixXd>& Quu, double reg,
                    Factor& f) {
  const int N = static_cast<int>(knots.size()) - 1;
  const dense::Kernels& ops = dense::kernels();
  f.P.resize(N + 1);
  f.K.resize(N);
  f.Qux.resize(N);
  f.llt.resize(N);
  f.P[N] = Qxx[N];
  for (int k = N - 1; k >= 0; --k) {
    const LQKnot& kn = knots[k];
    const int n = static_cast<int>(kn.A.cols()), m = kn.nu();
    const MatrixXd& Pn = f.P[k + 1];
    MatrixXd& qux = f.Qux[k];
    qux.resize(m, n);
    if (kn.A.rows() == n && Pn.rows() == n) {
      f.qxx.resize(n, n);
      f.quu.resize(m, m);
      f.work.resize(2 * n + m, n);
      ops.q_blocks(n, m, Pn.data(), 0.0, kn.A.data(), kn.B.data(), Qxx[k].data(),
                   Qxu[k].data(), Quu[k].data(), f.qxx.data(), qux.data(), f.quu.data(),
                   f.work.data());
    } else {  // a knot that changes the state dimension
      const MatrixXd PA = Pn * kn.A;
      f.qxx = Qxx[k] + kn.A.transpose() * PA;
      qux = Qxu[k].transpose() + kn.B.transpose() * PA;
      f.quu = Quu[k] + kn.B.transpose() * Pn * kn.B;
      f.quu = 0.5 * (f.quu + f.quu.transpose()).eval();
    }
    MatrixXd& Pk = f.P[k];
    Pk.resize(n, n);
    if (m) {
      f.quu.diagonal().array() += reg;
      f.llt[k].compute(f.quu);
      if (f.llt[k].info() != Eigen::Success) return false;
      f.K[k] = -f.llt[k].solve(qux);
      ops.value_hessian(n, m, f.qxx.data(), qux.data(), f.K[k].data(), Pk.data());
    } else {
      f.K[k] = MatrixXd::Zero(0, n);
      Pk = 0.5 * (f.qxx + f.qxx.transpose());
    }
    if (!Pk.allFinite()) return false;
  }
  return true;
}

// (dx, du) of the LQ problem with gradients gx, gu and no dynamics offsets
void riccati_solve(const std::vector<LQKnot>& knots, const Factor& f,
                   const std::vector<VectorXd>& gx, const std::vector<VectorXd>& gu,
                   std::vector<VectorXd>& dx, std::vector<VectorXd>& du) {
  const int N = static_cast<int>(knots.size()) - 1;
  std::vector<VectorXd> p(N + 1), kff(N);
  p[N] = gx[N];
  for (int k = N - 1; k >= 0; --k) {
    const LQKnot& kn = knots[k];
    const VectorXd qx = gx[k] + kn.A.transpose() * p[k + 1];
    if (kn.nu()) {
      const VectorXd qu = gu[k] + kn.B.transpose() * p[k + 1];
      kff[k] = -f.llt[k].solve(qu);
      p[k] = qx + f.Qux[k].transpose() * kff[k];
    } else {
      kff[k] = VectorXd::Zero(0);
      p[k] = qx;
    }
  }
  dx.assign(N + 1, VectorXd());
  du.assign(N + 1, VectorXd::Zero(0));
  dx[0] = VectorXd::Zero(gx[0].size());
  for (int k = 0; k < N; ++k) {
    const LQKnot& kn = knots[k];
    du[k] = f.K[k] * dx[k] + kff[k];
    dx[k + 1] = kn.A * dx[k] + kn.B * du[k];
  }
}

// gradients of the Lagrangian without the dynamics terms (see _dual_residual), and in cx, cu
// those of the QP's objective alone (Q dx + S du + q, R du + S' dx + r)
void dual_residual(const std::vector<LQKnot>& knots, const std::vector<KnotRows>& rows,
                   const std::vector<Ineq>& ineq, const std::vector<VectorXd>& dx,
                   const std::vector<VectorXd>& du, const std::vector<Sets>& z,
                   const std::vector<VectorXd>& s, std::vector<VectorXd>& rx,
                   std::vector<VectorXd>& ru, std::vector<VectorXd>& rs,
                   std::vector<VectorXd>& cx, std::vector<VectorXd>& cu) {
  const int N = static_cast<int>(knots.size()) - 1;
  rx.resize(N + 1);
  ru.resize(N);
  rs.resize(N + 1);
  cx.resize(N + 1);
  cu.resize(N + 1);
  for (int k = 0; k <= N; ++k) {
    const LQKnot& kn = knots[k];
    cx[k] = kn.q;
    cx[k].noalias() += kn.Q * dx[k];
    if (k < N) {
      cx[k].noalias() += kn.S * du[k];
      cu[k] = kn.r;
      cu[k].noalias() += kn.R * du[k];
      cu[k].noalias() += kn.S.transpose() * dx[k];
    } else {
      cu[k] = VectorXd::Zero(0);
    }
    const VectorXd mzr = (z[k].v[U] - z[k].v[L]).matrix();
    rx[k] = cx[k];
    VectorXd gu = k < N ? VectorXd(cu[k] - (z[k].v[BL] - z[k].v[BU]).matrix()) : VectorXd();
    rows[k].add_transpose(mzr, rx[k], gu);
    if (k < N) ru[k] = std::move(gu);
    rs[k] = ineq[k]
                .el.select(ineq[k].price + ineq[k].price2 * s[k].array() - z[k].v[L] - z[k].v[U] -
                               z[k].v[S],
                           0.0)
                .matrix();
  }
}

std::vector<VectorXd> adjoint(const std::vector<LQKnot>& knots, const std::vector<VectorXd>& rx) {
  const int N = static_cast<int>(knots.size()) - 1;
  std::vector<VectorXd> lam(N + 1);
  lam[N] = rx[N];
  for (int k = N - 1; k >= 0; --k) lam[k] = rx[k] + knots[k].A.transpose() * lam[k + 1];
  return lam;
}

double step_to_boundary(const std::vector<Sets>& v, const std::vector<Sets>& dv, double tau) {
  double alpha = 1.0;
  for (size_t k = 0; k < v.size(); ++k)
    for (int n = 0; n < NSETS; ++n) {
      const ArrayXd& x = v[k].v[n];
      const ArrayXd& d = dv[k].v[n];
      for (Eigen::Index i = 0; i < x.size(); ++i)
        if (d[i] < 0) alpha = std::min(alpha, -tau * x[i] / d[i]);
    }
  return alpha;
}

double max_abs(const std::vector<VectorXd>& vs) {
  double m = 0.0;
  for (const auto& v : vs)
    if (v.size()) m = std::max(m, v.cwiseAbs().maxCoeff());
  return m;
}

}  // namespace

IPResult solve_lq_qp(const std::vector<LQKnot>& knots, const IPSettings& st) {
  const int N = static_cast<int>(knots.size()) - 1;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<Ineq> ineq;
  ineq.reserve(N + 1);
  for (const auto& kn : knots) ineq.emplace_back(kn, st.big);
  std::vector<KnotRows> rows;
  rows.reserve(N + 1);
  for (const auto& kn : knots) rows.emplace_back(kn);
  std::vector<VectorXd> dx(N + 1), du(N + 1), s(N + 1), a(N + 1);
  for (int k = 0; k < N; ++k) {
    const Ineq& iq = ineq[k];
    du[k] = ArrayXd::Zero(knots[k].nu())
                .max(iq.m[BL].select(iq.blo, -inf))
                .min(iq.m[BU].select(iq.bhi, inf))
                .matrix();
  }
  du[N] = VectorXd::Zero(0);
  dx[0] = VectorXd::Zero(knots[0].Q.rows());
  for (int k = 0; k < N; ++k) dx[k + 1] = knots[k].A * dx[k] + knots[k].B * du[k] + knots[k].c;
  for (int k = 0; k <= N; ++k) a[k] = rows[k].times(dx[k], du[k]);
  std::vector<Sets> t(N + 1), z(N + 1), rp(N + 1);
  for (int k = 0; k <= N; ++k) {
    const Ineq& iq = ineq[k];
    const ArrayXd ak = a[k].array();
    const ArrayXd excess = iq.m[L].select(iq.lo - ak, 0.0).max(iq.m[U].select(ak - iq.hi, 0.0));
    s[k] = iq.el.select(excess.max(0.0) + 1.0, 0.0).matrix();
    ArrayXd vals[NSETS];
    iq.values(ak, s[k].array(), du[k].array(), vals);
    for (int n = 0; n < NSETS; ++n) {
      t[k].v[n] = iq.m[n].select(vals[n].max(1.0), 1.0);
      z[k].v[n] = iq.m[n].select(ArrayXd::Ones(vals[n].size()), 0.0);
    }
    const ArrayXd cap = iq.el.select((iq.price + iq.price2 * s[k].array()) / 3.0, 1.0);
    for (int n : {L, U, S}) {
      const ArrayXd capped = cap.max(1e-8).min(1.0);
      z[k].v[n] = (z[k].v[n] > 0).select(capped, 0.0);
    }
  }
  double scale = 1.0, price_scale = 1.0;
  for (const auto& kn : knots) {
    if (kn.q.size()) scale = std::max(scale, kn.q.cwiseAbs().maxCoeff());
    if (kn.r.size()) scale = std::max(scale, kn.r.cwiseAbs().maxCoeff());
  }
  for (const auto& iq : ineq)
    if (iq.price.size()) price_scale = std::max(price_scale, (iq.price + iq.price2).maxCoeff());

  IPResult res;
  res.status = "max_iterations";
  Factor fac;
  bool have_fac = false;
  int it = 0;
  // the scaled residual at its last halving, and that iteration (status stalled)
  double ref = std::numeric_limits<double>::infinity();
  int ref_it = 0;
  std::vector<VectorXd> rx, ru, rs, cx, cu;
  std::vector<ArrayXd> Wss(N + 1), Was(N + 1);
  std::vector<MatrixXd> Hxx(N + 1), Hxu(N + 1), Huu(N + 1);
  for (it = 1; it <= st.max_iterations; ++it) {
    int nm = 0;
    double mu_sum = 0.0, r_primal = 0.0;
    for (int k = 0; k <= N; ++k) {
      a[k] = rows[k].times(dx[k], du[k]);
      ArrayXd vals[NSETS];
      ineq[k].values(a[k].array(), s[k].array(), du[k].array(), vals);
      for (int n = 0; n < NSETS; ++n) {
        const Mask& m = ineq[k].m[n];
        rp[k].v[n] = m.select(vals[n] - t[k].v[n], 0.0);
        nm += static_cast<int>(m.count());
        mu_sum += m.select(t[k].v[n] * z[k].v[n], 0.0).sum();
        if (rp[k].v[n].size()) r_primal = std::max(r_primal, rp[k].v[n].abs().maxCoeff());
      }
    }
    const double mu = mu_sum / std::max(nm, 1);
    dual_residual(knots, rows, ineq, dx, du, z, s, rx, ru, rs, cx, cu);
    const std::vector<VectorXd> lam = adjoint(knots, rx);
    for (int k = 0; k < N; ++k) ru[k] += knots[k].B.transpose() * lam[k + 1];
    const double r_dual = max_abs(ru), r_dual_s = max_abs(rs);
    res.primal = r_primal;
    res.dual = r_dual;
    res.dual_slack = r_dual_s;
    res.complementarity = mu;
    res.scale = scale;
    if (r_primal < st.tolerance && r_dual < st.tolerance * scale &&
        r_dual_s < st.tolerance * price_scale && mu < st.tolerance * scale) {
      res.status = "solved";
      it -= 1;
      break;
    }
    const double r_scaled =
        std::max({r_primal, r_dual / scale, r_dual_s / price_scale, mu / scale});
    if (r_scaled < 0.5 * ref) {
      ref = r_scaled;
      ref_it = it;
    } else if (it - ref_it >= st.stall_iterations && r_scaled <= st.stall_tolerance) {
      res.status = "stalled";
      it -= 1;
      break;
    }
    // Newton matrices
    std::vector<Sets> sig(N + 1);
    for (int k = 0; k <= N; ++k) {
      const LQKnot& kn = knots[k];
      const Ineq& iq = ineq[k];
      for (int n = 0; n < NSETS; ++n) sig[k].v[n] = iq.m[n].select(z[k].v[n] / t[k].v[n], 0.0);
      const ArrayXd waa = sig[k].v[L] + sig[k].v[U];
      Was[k] = iq.el.select(sig[k].v[L] - sig[k].v[U], 0.0);
      Wss[k] = iq.el.select(sig[k].v[L] + sig[k].v[U] + sig[k].v[S] + iq.price2, 1.0) +
               st.regularisation;
      const ArrayXd weff = waa - Was[k] * Was[k] / Wss[k];
      // Q + G' diag(weff) G, the bounds on one variable as diagonal entries
      const KnotRows& kr = rows[k];
      Hxx[k] = kn.Q;
      Hxu[k] = k < N ? kn.S : MatrixXd::Zero(kn.Q.rows(), 0);
      Huu[k] = k < N ? kn.R : MatrixXd::Zero(0, 0);
      if (!kr.dense.empty()) {
        const VectorXd wd = weff(kr.dense).matrix();
        const MatrixXd WGx = wd.asDiagonal() * kr.G_x;
        Hxx[k].noalias() += kr.G_x.transpose() * WGx;
        if (k < N) {
          Hxu[k].noalias() += WGx.transpose() * kr.G_u;
          Huu[k].noalias() += kr.G_u.transpose() * (wd.asDiagonal() * kr.G_u);
        }
      }
      const Eigen::Index nx = kn.Q.rows();
      for (size_t j = 0; j < kr.one_row.size(); ++j) {
        const double w = weff[kr.one_row[j]] * kr.one_val[j] * kr.one_val[j];
        const Eigen::Index c = kr.one_col[j];
        if (c < nx)
          Hxx[k](c, c) += w;
        else
          Huu[k](c - nx, c - nx) += w;
      }
      if (k < N) Huu[k].diagonal() += (sig[k].v[BL] + sig[k].v[BU]).matrix();
    }
    have_fac = false;
    double hmax = 1.0;  // retries relative to the largest Hessian entry (see ipqp.py)
    for (const auto& h : Huu)
      if (h.size()) hmax = std::max(hmax, h.diagonal().cwiseAbs().maxCoeff());
    if (!std::isfinite(hmax)) {  // a non-finite Hessian: no regularisation helps (and the
      res.status = "failed";     // retries below would never end, reg <= inf for ever)
      break;
    }
    for (double reg = st.regularisation; reg <= 1e-4 * hmax;
         reg = 100.0 * std::max(reg, st.regularisation * hmax)) {
      if (riccati_factor(knots, Hxx, Hxu, Huu, reg, fac)) {
        have_fac = true;
        break;
      }
    }
    if (!have_fac) {
      res.status = "failed";
      break;
    }
    std::vector<VectorXd> Dx, Du, Ds(N + 1);
    std::vector<Sets> Dt(N + 1), Dz(N + 1);
    auto direction = [&](const std::vector<Sets>& rc) {
      std::vector<VectorXd> gx(N + 1), gu(N + 1);
      std::vector<ArrayXd> gs_all(N + 1);
      for (int k = 0; k <= N; ++k) {
        const LQKnot& kn = knots[k];
        const Ineq& iq = ineq[k];
        ArrayXd phi[NSETS];
        for (int n = 0; n < NSETS; ++n)
          phi[n] = iq.m[n].select((rc[k].v[n] + z[k].v[n] * rp[k].v[n]) / t[k].v[n], 0.0);
        const ArrayXd ga = -(z[k].v[L] - z[k].v[U]) + phi[L] - phi[U];
        const ArrayXd gs = iq.el.select(
            iq.price + iq.price2 * s[k].array() - z[k].v[L] - z[k].v[U] - z[k].v[S] + phi[L] +
                phi[U] + phi[S],
            0.0);
        const VectorXd gred = (ga - Was[k] * gs / Wss[k]).matrix();
        gx[k] = cx[k];
        if (k < N)
          gu[k] = cu[k] - (z[k].v[BL] - z[k].v[BU]).matrix() + (phi[BL] - phi[BU]).matrix();
        else
          gu[k] = VectorXd::Zero(0);
        rows[k].add_transpose(gred, gx[k], gu[k]);
        gs_all[k] = gs;
      }
      riccati_solve(knots, fac, gx, gu, Dx, Du);
      for (int k = 0; k <= N; ++k) {
        const Ineq& iq = ineq[k];
        const ArrayXd Da = rows[k].times(Dx[k], Du[k]).array();
        const ArrayXd dsk = iq.el.select(-(Was[k] * Da + gs_all[k]) / Wss[k], 0.0);
        const ArrayXd Dua = Du[k].array();
        ArrayXd lin[NSETS] = {Da + dsk, -Da + dsk, dsk, Dua, -Dua};
        for (int n = 0; n < NSETS; ++n) {
          const Mask& m = iq.m[n];
          Dt[k].v[n] = m.select(lin[n] + rp[k].v[n], 0.0);
          Dz[k].v[n] = m.select(-(rc[k].v[n] + z[k].v[n] * Dt[k].v[n]) / t[k].v[n], 0.0);
        }
        Ds[k] = dsk.matrix();
      }
    };
    std::vector<Sets> rc(N + 1);
    for (int k = 0; k <= N; ++k)
      for (int n = 0; n < NSETS; ++n) rc[k].v[n] = t[k].v[n] * z[k].v[n];
    direction(rc);
    double ap = step_to_boundary(t, Dt, 1.0), ad = step_to_boundary(z, Dz, 1.0);
    double mu_aff_sum = 0.0;
    for (int k = 0; k <= N; ++k)
      for (int n = 0; n < NSETS; ++n)
        mu_aff_sum += ineq[k].m[n]
                          .select((t[k].v[n] + ap * Dt[k].v[n]) * (z[k].v[n] + ad * Dz[k].v[n]),
                                  0.0)
                          .sum();
    const double mu_aff = mu_aff_sum / std::max(nm, 1);
    const double sigma = std::min(1.0, std::pow(mu_aff / std::max(mu, 1e-300), 3));
    const double target = std::max(sigma * mu, 0.1 * st.tolerance * scale);
    for (int k = 0; k <= N; ++k)
      for (int n = 0; n < NSETS; ++n)
        rc[k].v[n] = t[k].v[n] * z[k].v[n] + Dt[k].v[n] * Dz[k].v[n] - target;
    direction(rc);
    ap = step_to_boundary(t, Dt, st.boundary);
    ad = step_to_boundary(z, Dz, st.boundary);
    for (int k = 0; k <= N; ++k) {
      dx[k] += ap * Dx[k];
      du[k] += ap * Du[k];
      s[k] += ap * Ds[k];
      for (int n = 0; n < NSETS; ++n) {
        const Mask& m = ineq[k].m[n];
        t[k].v[n] = m.select(t[k].v[n] + ap * Dt[k].v[n], 1.0);
        z[k].v[n] = m.select(z[k].v[n] + ad * Dz[k].v[n], 0.0);
      }
    }
    bool finite = true;  // diverged (e.g. contradictory hard rows): see ipqp.py
    for (int k = 0; k <= N; ++k)
      finite = finite && dx[k].allFinite() && du[k].allFinite() && s[k].allFinite();
    if (!finite) {
      res.status = "failed";
      break;
    }
  }
  if (it > st.max_iterations) it = st.max_iterations;
  dual_residual(knots, rows, ineq, dx, du, z, s, rx, ru, rs, cx, cu);
  res.costate = adjoint(knots, rx);
  double obj = 0.0, elastic = 0.0, ssum = 0.0;
  for (int k = 0; k <= N; ++k) {
    const LQKnot& kn = knots[k];
    obj += 0.5 * dx[k].dot(kn.Q * dx[k]) + kn.q.dot(dx[k]);
    if (k < N)
      obj += 0.5 * du[k].dot(kn.R * du[k]) + dx[k].dot(kn.S * du[k]) + kn.r.dot(du[k]);
    const ArrayXd sk = s[k].array();
    elastic += ineq[k].el.select(ineq[k].price * sk + 0.5 * ineq[k].price2 * sk * sk, 0.0).sum();
    ssum += ineq[k].el.select(s[k].array(), 0.0).sum();
  }
  res.iterations = it;
  res.objective = obj + elastic;
  res.elastic = elastic;
  res.slack_sum = ssum;
  res.dx = dx;
  du.resize(N);
  res.du = du;
  res.s = s;
  for (int k = 0; k <= N; ++k) res.z_row.push_back((z[k].v[L] - z[k].v[U]).matrix());
  for (int k = 0; k < N; ++k) res.z_box.push_back((z[k].v[BL] - z[k].v[BU]).matrix());
  if (have_fac) {
    res.K = fac.K;
  } else {  // no factorisation of the last point: no feedback
    for (int k = 0; k < N; ++k) res.K.push_back(MatrixXd::Zero(knots[k].nu(), knots[k].Q.rows()));
  }
  return res;
}

}  // namespace wbto
