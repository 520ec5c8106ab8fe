// The abstract multi-stage problem of the compiled solvers (the C++ side of
// wbto/solvers/problem.py): a state space, running knots and a terminal knot. The solvers know
// nothing else. A knot is immutable; its data (create_data) holds the work buffers.
//
// Running knot k maps (x_k, u_k) to x_{k+1} = f_k(x_k, u_k) and costs l_k(x_k, u_k);
// calc_diff fills the derivatives in tangent coordinates: Fx (ndx, ndx), Fu (ndx, nu), Lx
// (ndx), Lu (nu), Lxx (ndx, ndx), Lxu (ndx, nu), Luu (nu, nu); optional rows
// g_lower <= g(x, u) <= g_upper (nc) with Gx (nc, ndx), Gu (nc, nu). A terminal knot has nu = 0
// and fills cost, Lx, Lxx (and g, Gx).
#pragma once

#include <Eigen/Dense>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace wbto {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

class StateSpace {
 public:
  int nx = 0, ndx = 0;
  virtual ~StateSpace() = default;
  // x ⊕ dx: (nx), (ndx) -> (nx)
  virtual void integrate(const Vec& x, const Vec& dx, Vec& out) const = 0;
  // x1 ⊖ x0: (ndx)
  virtual void difference(const Vec& x0, const Vec& x1, Vec& out) const = 0;
};

class EuclideanSpace : public StateSpace {
 public:
  explicit EuclideanSpace(int n) { nx = ndx = n; }
  void integrate(const Vec& x, const Vec& dx, Vec& out) const override { out = x + dx; }
  void difference(const Vec& x0, const Vec& x1, Vec& out) const override { out = x1 - x0; }
};

struct KnotData {
  KnotData(int nx, int ndx, int nu, int nc)
      : xnext(Vec::Zero(nx)), Fx(Mat::Zero(ndx, ndx)), Fu(Mat::Zero(ndx, nu)),
        Lx(Vec::Zero(ndx)), Lu(Vec::Zero(nu)), Lxx(Mat::Zero(ndx, ndx)), Lxu(Mat::Zero(ndx, nu)),
        Luu(Mat::Zero(nu, nu)), g(Vec::Zero(nc)), Gx(Mat::Zero(nc, ndx)), Gu(Mat::Zero(nc, nu)) {}
  virtual ~KnotData() = default;
  Vec xnext;
  double cost = 0.0;
  Mat Fx, Fu;
  Vec Lx, Lu;
  Mat Lxx, Lxu, Luu;
  Vec g;
  Mat Gx, Gu;
};

class Knot {
 public:
  int nx = 0, ndx = 0, nu = 0, nc = 0;
  bool terminal = false;
  bool nonnegative_cost = false;  // data.cost is never negative (sums of weighted squares)
  Vec u_lower, u_upper;           // (nu) control box, +-inf where open
  Vec g_lower, g_upper;           // (nc)
  std::vector<std::string> g_kinds;
  virtual ~Knot() = default;
  virtual std::unique_ptr<KnotData> create_data() const {
    return std::make_unique<KnotData>(nx, ndx, nu, nc);
  }
  // fill data.xnext (running knots), data.cost and data.g
  virtual void calc(KnotData& data, const Vec& x, const Vec& u) const = 0;
  // fill the derivatives; calc has been called at the same point
  virtual void calc_diff(KnotData& data, const Vec& x, const Vec& u) const = 0;
  double cost_lower_bound() const {
    return nonnegative_cost ? 0.0 : -std::numeric_limits<double>::infinity();
  }
};

struct Problem {
  Vec x0;
  std::vector<std::shared_ptr<const Knot>> knots;  // N running knots
  std::shared_ptr<const Knot> terminal;
  std::shared_ptr<const StateSpace> state;
  int horizon() const { return static_cast<int>(knots.size()); }
};

}  // namespace wbto
