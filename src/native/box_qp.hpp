// Box-constrained QP by projected Newton (the C++ twin of wbto/solvers/box_qp.py; Bertsekas
// 1982, Tassa, Mansard, Todorov ICRA 2014): min_du 0.5 du' H du + g' du, lb <= du <= ub, with
// the free set whose Cholesky factor gives the feedback gains.
#pragma once

#include <stdexcept>
#include <vector>

#include "problem.hpp"

namespace wbto {

// a Cholesky factorisation that failed (H not positive definite): numpy's LinAlgError
struct FactorizationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct BoxQPResult {
  Vec du;                  // (n) minimiser
  std::vector<int> free;   // indices strictly inside their bounds
  Eigen::LLT<Mat> chol;    // factor of H[free][:, free] (valid when !free.empty())
  int iterations = 0;
};

// H (n, n) positive definite, g (n), bounds (n); raises FactorizationError
void solve_box_qp(const Mat& H, const Vec& g, const Vec& lb_in, const Vec& ub_in,
                  BoxQPResult& out, int max_iterations = 100, double tol = 1e-12);

}  // namespace wbto
