// The whole-horizon QP of an SQP iteration by a primal-dual interior point with Riccati
// Newton steps: the compiled twin of wbto/solvers/ipqp.py (same algorithm, statement by
// statement; tests/test_native_ipqp.py holds them together). See that module for the QP.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Dense>

namespace wbto {

// one knot of the QP; the terminal knot has nu = 0 and empty A, B, c
struct LQKnot {
  // Q (ndx, ndx), R (nu, nu), S (ndx, nu), A (ndx', ndx), B (ndx', nu), G_x (p, ndx), G_u (p, nu)
  Eigen::MatrixXd Q, R, S, A, B, G_x, G_u;
  Eigen::VectorXd q, r, c, lo, hi, price, du_lo, du_hi;  // price: l1 price per row (inf: hard)
  Eigen::VectorXd price2;  // quadratic price of the slacks (empty: 0)
  int nu() const { return static_cast<int>(R.rows()); }
  int p() const { return static_cast<int>(lo.size()); }
};

struct IPSettings {
  double tolerance = 1e-9;
  int max_iterations = 100;
  double boundary = 0.995;
  double regularisation = 1e-9;
  double big = 1e20;
  int stall_iterations = 10;  // status stalled: see wbto.solvers.ipqp.IPSettings
  double stall_tolerance = 1e-6;
};

struct IPResult {
  std::string status;  // solved | stalled | max_iterations | failed
  std::vector<Eigen::VectorXd> dx, du, s, z_row, z_box, costate;
  std::vector<Eigen::MatrixXd> K;
  int iterations = 0;
  double objective = 0.0, elastic = 0.0, slack_sum = 0.0;
  double primal = 0.0, dual = 0.0, dual_slack = 0.0, complementarity = 0.0, scale = 1.0;
};

IPResult solve_lq_qp(const std::vector<LQKnot>& knots, const IPSettings& settings);

}  // namespace wbto
