#include "box_qp.hpp"

#include <cmath>

namespace wbto {

namespace {

Mat sub(const Mat& H, const std::vector<int>& idx) {
  const int m = static_cast<int>(idx.size());
  Mat out(m, m);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) out(i, j) = H(idx[i], idx[j]);
  return out;
}

void factor(Eigen::LLT<Mat>& chol, const Mat& H) {
  chol.compute(H);
  if (chol.info() != Eigen::Success) throw FactorizationError("leading minor not positive definite");
}

double quad(const Mat& H, const Vec& g, const Vec& x) { return 0.5 * x.dot(H * x) + g.dot(x); }

}  // namespace

void solve_box_qp(const Mat& H, const Vec& g, const Vec& lb_in, const Vec& ub_in,
                  BoxQPResult& out, int max_iterations, double tol) {
  const int n = static_cast<int>(g.size());
  out.free.clear();
  out.iterations = 0;
  if (n == 0) {
    out.du.resize(0);
    return;
  }
  const Vec lb = lb_in.cwiseMin(0.0);  // the current control is feasible up to round-off
  const Vec ub = ub_in.cwiseMax(0.0);
  // unconstrained Newton step first: most knots never reach their bounds
  factor(out.chol, H);
  Vec du = -out.chol.solve(g);
  if ((du.array() >= lb.array()).all() && (du.array() <= ub.array()).all()) {
    out.du = du;
    for (int i = 0; i < n; ++i) out.free.push_back(i);
    return;
  }
  du = du.cwiseMax(lb).cwiseMin(ub);
  double value = quad(H, g, du);
  int it = 0;
  std::vector<int> free;
  Eigen::LLT<Mat> chol;
  for (it = 1; it <= max_iterations; ++it) {
    const Vec grad = g + H * du;
    free.clear();
    for (int i = 0; i < n; ++i) {
      const bool clamped = (du[i] <= lb[i] && grad[i] > 0) || (du[i] >= ub[i] && grad[i] < 0);
      if (!clamped) free.push_back(i);
    }
    if (free.empty()) {
      out.du = du;
      out.iterations = it;
      return;
    }
    factor(chol, sub(H, free));
    Vec gf(free.size());
    for (size_t i = 0; i < free.size(); ++i) gf[i] = grad[free[i]];
    if (gf.norm() < tol) break;
    const Vec sf = -chol.solve(gf);
    Vec step = Vec::Zero(n);
    for (size_t i = 0; i < free.size(); ++i) step[free[i]] = sf[i];
    // projected Armijo line search
    double alpha = 1.0, cand_value = 0.0;
    bool accepted = false;
    Vec cand(n);
    while (alpha > 1e-10) {
      cand = (du + alpha * step).cwiseMax(lb).cwiseMin(ub);
      cand_value = quad(H, g, cand);
      if (cand_value - value <= 0.1 * grad.dot(cand - du)) {
        accepted = true;
        break;
      }
      alpha *= 0.5;
    }
    if (!accepted) break;
    const double improvement = value - cand_value;
    du = cand;
    value = cand_value;
    if (improvement < tol * (1.0 + std::abs(value))) break;
  }
  if (it > max_iterations) it = max_iterations;
  const Vec grad = g + H * du;
  free.clear();
  for (int i = 0; i < n; ++i) {
    const bool fixed = (du[i] <= lb[i] && grad[i] > 0) || (du[i] >= ub[i] && grad[i] < 0) ||
                       du[i] <= lb[i] || du[i] >= ub[i];
    if (!fixed) free.push_back(i);
  }
  if (!free.empty()) factor(out.chol, sub(H, free));
  out.du = du;
  out.free = free;
  out.iterations = it;
}

}  // namespace wbto
