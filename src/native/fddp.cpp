#include "fddp.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "box_qp.hpp"
#include "dense_kernels.hpp"

namespace wbto {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

const char* STOP_CRITERION =
    "feasible (all gaps < gap_tolerance) and sum_k |projected Qu_k|^2 < stop_tolerance";

bool finite(const Eigen::Ref<const Mat>& a) { return a.size() == 0 || a.allFinite(); }

// the names of the non-finite arrays among (name, array) pairs
struct Check {
  std::vector<std::string> bad;
  Check& operator()(const char* name, const Eigen::Ref<const Mat>& a) {
    if (!finite(a)) bad.emplace_back(name);
    return *this;
  }
  Check& operator()(const char* name, double v) {
    if (!std::isfinite(v)) bad.emplace_back(name);
    return *this;
  }
  void raise(const char* where, int knot) const {
    if (!bad.empty()) throw NumericalFailure(where, knot, bad);
  }
};

Eigen::Map<const Mat> col(const Vec& v) { return Eigen::Map<const Mat>(v.data(), v.size(), 1); }

}  // namespace

NumericalFailure::NumericalFailure(std::string where_, int knot_, std::vector<std::string> names,
                                   std::string message)
    : std::runtime_error("numerical failure"), where(std::move(where_)), knot(knot_),
      nonfinite(std::move(names)) {
  if (!message.empty()) {
    text = message;
  } else {
    std::ostringstream os;
    os << "non-finite ";
    for (size_t i = 0; i < nonfinite.size(); ++i) os << (i ? ", " : "") << nonfinite[i];
    os << " in " << where;
    if (knot >= 0) os << " at knot " << knot;
    text = os.str();
  }
}

BoxFDDP::BoxFDDP(Problem problem, FddpSettings settings)
    : problem_(std::move(problem)), s_(settings) {
  for (const auto& knot : problem_.knots) datas_.push_back(knot->create_data());
  terminal_data_ = problem_.terminal->create_data();
  timings_ = {{"calc", 0.0}, {"calc_diff", 0.0}, {"backward", 0.0}, {"forward", 0.0}};
}

double BoxFDDP::calc(const std::vector<Vec>& xs, const std::vector<Vec>& us, Datas& datas,
                     KnotData& terminal) {
  const auto t0 = Clock::now();
  double cost = 0.0;
  const int N = problem_.horizon();
  for (int t = 0; t < N; ++t) {
    Check()("x", col(xs[t]))("u", col(us[t])).raise("initial", t);
    problem_.knots[t]->calc(*datas[t], xs[t], us[t]);
    Check()("cost", datas[t]->cost)("xnext", col(datas[t]->xnext)).raise("initial", t);
    cost += datas[t]->cost;
  }
  Check()("x", col(xs[N])).raise("initial", N);
  const Vec none;
  problem_.terminal->calc(terminal, xs[N], none);
  Check()("terminal_cost", terminal.cost).raise("initial", N);
  cost += terminal.cost;
  timings_["calc"] += seconds_since(t0);
  return cost;
}

void BoxFDDP::gaps(const std::vector<Vec>& xs, std::vector<Vec>& fs) const {
  const int N = problem_.horizon();
  fs.resize(N + 1);
  problem_.state->difference(xs[0], problem_.x0, fs[0]);
  for (int t = 0; t < N; ++t) problem_.state->difference(xs[t + 1], datas_[t]->xnext, fs[t + 1]);
}

void BoxFDDP::calc_diff(const std::vector<Vec>& xs, const std::vector<Vec>& us) {
  const auto t0 = Clock::now();
  const int N = problem_.horizon();
  for (int t = 0; t < N; ++t) {
    KnotData& d = *datas_[t];
    problem_.knots[t]->calc_diff(d, xs[t], us[t]);
    Check()("Fx", d.Fx)("Fu", d.Fu)("Lx", col(d.Lx))("Lu", col(d.Lu))("Lxx", d.Lxx)(
        "Lxu", d.Lxu)("Luu", d.Luu)("g", col(d.g))("Gx", d.Gx)("Gu", d.Gu)
        .raise("calc_diff", t);
  }
  const Vec none;
  KnotData& td = *terminal_data_;
  problem_.terminal->calc_diff(td, xs[N], none);
  Check()("Lx", col(td.Lx))("Lxx", td.Lxx)("g", col(td.g))("Gx", td.Gx).raise("calc_diff", N);
  timings_["calc_diff"] += seconds_since(t0);
}

double BoxFDDP::backward(const std::vector<Vec>& us, const std::vector<Vec>& fs, double reg,
                         bool feasible, double& dg, double& dq) {
  const auto t0 = Clock::now();
  const int N = problem_.horizon();
  Vx_.resize(N + 1);
  Vxx_.resize(N + 1);
  k_.resize(N);
  K_.resize(N);
  const KnotData& td = *terminal_data_;
  Vxx_[N] = td.Lxx;
  Vx_[N] = td.Lx;
  if (!feasible) Vx_[N] = Vx_[N] + Vxx_[N] * fs[N];
  dg = dq = 0.0;
  double stop = 0.0;
  BoxQPResult qp;
  Mat Qxx, Quu, Qux;
  Vec Qx, Qu, work;
  // the matrix-matrix products (dense_kernels.hpp): Qxx, Qux, Quu and the value Hessian
  const dense::Kernels& dense_ops = dense::kernels();
  for (int t = N - 1; t >= 0; --t) {
    const KnotData& d = *datas_[t];
    const Knot& knot = *problem_.knots[t];
    const int nu = knot.nu;
    const int ndx = static_cast<int>(d.Fx.rows());
    Qx = d.Lx;
    Qx.noalias() += d.Fx.transpose() * Vx_[t + 1];
    Qxx.resize(ndx, ndx);
    Quu.resize(nu, nu);
    Qux.resize(nu, ndx);
    work.resize((2 * ndx + nu) * ndx);
    dense_ops.q_blocks(ndx, nu, Vxx_[t + 1].data(), reg, d.Fx.data(), d.Fu.data(), d.Lxx.data(),
                       d.Lxu.data(), d.Luu.data(), Qxx.data(), Qux.data(), Quu.data(),
                       work.data());
    if (nu == 0) {
      Vx_[t] = Qx;
      Vxx_[t] = Qxx;  // symmetric as the kernel returns it
      k_[t].resize(0);
      K_[t].resize(0, Qx.size());
    } else {
      Qu = d.Lu;
      Qu.noalias() += d.Fu.transpose() * Vx_[t + 1];
      Quu.diagonal().array() += reg;
      Check()("Qu", col(Qu))("Quu", Quu)("Qux", Qux).raise("backward", t);
      try {
        solve_box_qp(Quu, Qu, knot.u_lower - us[t], knot.u_upper - us[t], qp);
      } catch (const FactorizationError&) {
        last_failure_knot_ = t;
        last_failure_reason_ = "box-QP Cholesky factorisation of Quu failed";
        throw;
      }
      k_[t] = qp.du;
      Mat& Kt = K_[t];
      const int m = static_cast<int>(qp.free.size());
      if (m == nu) {  // no bound active: K = -Quu^-1 Qux
        Kt = Qux;
        qp.chol.solveInPlace(Kt);
        Kt = -Kt;
      } else {  // rows of the free controls only; the clamped ones get no feedback
        Kt.setZero(nu, ndx);
        if (m > 0) {
          Mat rhs(m, ndx);
          for (int i = 0; i < m; ++i) rhs.row(i) = Qux.row(qp.free[i]);
          const Mat sol = qp.chol.solve(rhs);
          for (int i = 0; i < m; ++i) Kt.row(qp.free[i]) = -sol.row(i);
        }
      }
      // value gradient and Hessian along the closed-loop policy (Crocoddyl's form)
      Vx_[t] = Qx;
      Vx_[t].noalias() += Kt.transpose() * Qu;
      Vxx_[t].resize(ndx, ndx);
      dense_ops.value_hessian(ndx, nu, Qxx.data(), Qux.data(), Kt.data(), Vxx_[t].data());
      const Vec& kt = k_[t];
      dg += Qu.dot(kt);
      dq += kt.dot(Quu * kt);
      // projected gradient: drop components pushing against an active bound
      for (int i = 0; i < nu; ++i) {
        const bool at_lower = us[t][i] <= knot.u_lower[i] + 1e-10;
        const bool at_upper = us[t][i] >= knot.u_upper[i] - 1e-10;
        const double gi = ((at_lower && Qu[i] > 0) || (at_upper && Qu[i] < 0)) ? 0.0 : Qu[i];
        stop += gi * gi;
      }
    }
    if (!(finite(col(Vx_[t])) && finite(Vxx_[t]))) {
      last_failure_knot_ = t;
      last_failure_reason_ = "non-finite value function (Vx, Vxx)";
      throw FactorizationError("non-finite value function");
    }
    if (!feasible) Vx_[t] += Vxx_[t] * fs[t];
  }
  timings_["backward"] += seconds_since(t0);
  return stop;
}

bool BoxFDDP::forward(const std::vector<Vec>& xs, const std::vector<Vec>& us,
                      const std::vector<Vec>& fs, double alpha, const double* bound,
                      std::vector<Vec>& xs_try, std::vector<Vec>& us_try, double& cost) {
  const auto t0 = Clock::now();
  const StateSpace& state = *problem_.state;
  const int N = problem_.horizon();
  xs_try.resize(N + 1);
  us_try.resize(N);
  state.integrate(problem_.x0, (alpha - 1.0) * fs[0], xs_try[0]);
  cost = 0.0;
  Vec dx, xnext;
  for (int t = 0; t < N; ++t) {
    const Knot& knot = *problem_.knots[t];
    KnotData& data = *try_datas_[t];
    state.difference(xs[t], xs_try[t], dx);
    Vec u = us[t] + alpha * k_[t];
    u.noalias() += K_[t] * dx;
    us_try[t] = u.cwiseMax(knot.u_lower).cwiseMin(knot.u_upper);
    knot.calc(data, xs_try[t], us_try[t]);
    cost += data.cost;
    if (bound != nullptr && cost + tail_[t] > *bound) {
      timings_["forward"] += seconds_since(t0);
      ++trials_cut_;
      cost = std::numeric_limits<double>::infinity();
      return false;
    }
    if (alpha != 1.0) {
      state.integrate(data.xnext, (alpha - 1.0) * fs[t + 1], xnext);
    } else {
      xnext = data.xnext;
    }
    if (!std::isfinite(xnext.sum() + data.cost)) {
      timings_["forward"] += seconds_since(t0);
      has_trial_fault_ = true;
      trial_knot_ = t;
      trial_alpha_ = alpha;
      cost = std::numeric_limits<double>::infinity();
      return false;
    }
    xs_try[t + 1] = xnext;
  }
  const Vec none;
  problem_.terminal->calc(*try_terminal_, xs_try[N], none);
  cost += try_terminal_->cost;
  timings_["forward"] += seconds_since(t0);
  return true;
}

std::optional<double> BoxFDDP::rejection_bound(double cost, double d0, double d1,
                                               double alpha) const {
  const double expected = alpha * (d0 + 0.5 * alpha * d1);
  double bound;
  if (expected >= 0) {
    if (std::abs(d0) < 1e-12) return std::nullopt;
    bound = cost - s_.accept_step * expected;
  } else {
    bound = cost - s_.accept_neg_step * expected;
  }
  return bound + 1e-9 * std::max(std::abs(cost), 1.0);
}

double BoxFDDP::update_regularization(double reg, double alpha, bool accepted) const {
  if (alpha <= s_.step_increase_reg || !accepted)
    return std::min(std::max(reg * s_.reg_increase, s_.reg_min), s_.reg_max * 10);
  if (alpha >= s_.step_decrease_reg) return std::max(reg / s_.reg_decrease, s_.reg_min);
  return reg;
}

void BoxFDDP::rollout(const std::vector<Vec>& us, std::vector<Vec>& xs) {
  const int N = problem_.horizon();
  xs.assign(1, problem_.x0);
  for (int t = 0; t < N; ++t) {
    auto data = problem_.knots[t]->create_data();
    problem_.knots[t]->calc(*data, xs.back(), us[t]);
    xs.push_back(data->xnext);
  }
}

FddpResult BoxFDDP::solve(const std::vector<Vec>& xs_init, const std::vector<Vec>& us_init,
                          const IterationCallback& callback) {
  const int N = problem_.horizon();
  const StateSpace& state = *problem_.state;
  FddpResult res;
  k_.assign(N, Vec());
  K_.assign(N, Mat());
  for (int t = 0; t < N; ++t) {
    k_[t] = Vec::Zero(problem_.knots[t]->nu);
    K_[t] = Mat::Zero(problem_.knots[t]->nu, problem_.knots[t]->ndx);
  }
  const auto start = Clock::now();
  last_failure_knot_ = -1;
  last_failure_reason_ = "rejected steps";
  has_trial_fault_ = false;
  int it = 0;
  std::vector<Vec> xs, us, fs;
  double cost = 0.0, max_gap = 0.0;
  bool feasible = false;
  auto finish = [&]() {
    timings_["total"] = seconds_since(start);
    res.timings = timings_;
    res.trials_cut = trials_cut_;
    res.k = k_;
    res.K = K_;
  };
  try {
    // settings
    std::vector<std::string> bad;
    const std::pair<const char*, double> checked[] = {
        {"stop_tolerance", s_.stop_tolerance}, {"gap_tolerance", s_.gap_tolerance},
        {"reg_initial", s_.reg_initial},       {"reg_min", s_.reg_min},
        {"reg_max", s_.reg_max},               {"reg_increase", s_.reg_increase},
        {"reg_decrease", s_.reg_decrease},     {"step_factor", s_.step_factor},
        {"min_step", s_.min_step}};
    std::string names;
    for (const auto& [name, value] : checked)
      if (!std::isfinite(value)) {
        bad.push_back(std::string("settings.") + name);
        names += (names.empty() ? "" : ", ") + std::string(name);
      }
    if (!bad.empty())
      throw NumericalFailure("settings", -1, bad, "non-finite solver settings: " + names);
    // start: controls clamped to the box, states given or rolled out
    us.resize(N);
    for (int t = 0; t < N; ++t) {
      const Knot& knot = *problem_.knots[t];
      const Vec u = us_init.empty() ? Vec::Zero(knot.nu) : us_init[t];
      us[t] = u.cwiseMax(knot.u_lower).cwiseMin(knot.u_upper);
      // np.clip keeps a NaN
      for (int i = 0; i < u.size(); ++i)
        if (std::isnan(u[i])) us[t][i] = u[i];
    }
    if (xs_init.empty()) {
      rollout(us, xs);
    } else {
      xs = xs_init;
    }
    try_datas_.clear();
    for (const auto& knot : problem_.knots) try_datas_.push_back(knot->create_data());
    try_terminal_ = problem_.terminal->create_data();
    cost = calc(xs, us, datas_, *terminal_data_);
    gaps(xs, fs);
    max_gap = 0.0;
    for (const auto& f : fs) max_gap = std::max(max_gap, f.cwiseAbs().maxCoeff());
    feasible = max_gap < s_.gap_tolerance;
  } catch (const NumericalFailure& err) {
    res.status = "numerical_failure";
    res.xs = xs_init.empty() ? std::vector<Vec>(N + 1, problem_.x0) : xs_init;
    if (us_init.empty()) {
      res.us.clear();
      for (int t = 0; t < N; ++t) res.us.push_back(Vec::Zero(problem_.knots[t]->nu));
    } else {
      res.us = us_init;
    }
    res.iterations = 0;
    res.cost = res.stop = res.max_gap = std::nan("");
    res.message = err.text;
    res.diagnostics = {true, 0, err.knot, err.where, err.text, err.nonfinite};
    finish();
    return res;
  }
  double reg = s_.reg_initial;
  // lower bounds of the cost of knots t+1.. and the terminal (trial cut-off)
  has_tail_ = true;
  {
    std::vector<double> bounds;
    for (const auto& knot : problem_.knots) bounds.push_back(knot->cost_lower_bound());
    bounds.push_back(problem_.terminal->cost_lower_bound());
    for (double b : bounds) has_tail_ = has_tail_ && std::isfinite(b);
    tail_.assign(N, 0.0);
    if (has_tail_) {
      double acc = bounds[N];
      for (int t = N - 1; t >= 0; --t) {
        tail_[t] = acc;
        acc += bounds[t];
      }
    }
  }
  std::string status = "max_iterations", message;
  double stop = std::numeric_limits<double>::infinity();
  bool need_diff = true;
  std::vector<Vec> xs_try, us_try;
  Vec dx;
  auto diverged = [&](int iteration) {
    Diagnostics d;
    d.set = true;
    d.iteration = iteration;
    d.knot = last_failure_knot_;
    d.where = last_failure_knot_ >= 0 ? "backward" : "forward";
    if (last_failure_reason_.find("value function") != std::string::npos)
      d.nonfinite = {"Vx"};
    d.message = "regularisation exceeded its maximum; last failure: " + last_failure_reason_;
    if (last_failure_knot_ >= 0) d.message += " at knot " + std::to_string(last_failure_knot_);
    d.has_trial = has_trial_fault_;
    d.trial_knot = trial_knot_;
    d.trial_alpha = trial_alpha_;
    return d;
  };
  bool completed = true;
  try {
    for (it = 1; it <= s_.max_iterations; ++it) {
      if (need_diff) calc_diff(xs, us);
      double dg_u = 0.0, dq_u = 0.0;
      bool div = false;
      while (true) {
        try {
          stop = backward(us, fs, reg, feasible, dg_u, dq_u);
          break;
        } catch (const FactorizationError&) {
          reg = std::max(reg * s_.reg_increase, s_.reg_min);
          if (reg > s_.reg_max) {
            status = "diverged";
            message = "regularisation exceeded its maximum";
            div = true;
            break;
          }
        }
      }
      if (div) {
        res.diagnostics = diverged(it);
        completed = false;
        break;
      }
      Check()("stop", stop)("dg", dg_u)("dq", dq_u).raise("backward", -1);
      if (feasible && stop < s_.stop_tolerance) {
        status = "converged";
        --it;  // this iteration only verified the criterion
        completed = false;
        break;
      }
      // expected-improvement model (Crocoddyl's FDDP)
      double d0_base = -dg_u, d1_base = -dq_u;
      if (!feasible) {
        for (int t = 0; t <= N; ++t) {
          d0_base -= Vx_[t].dot(fs[t]);
          d1_base += fs[t].dot(Vxx_[t] * fs[t]);
        }
      }
      double alpha = 1.0, cost_try = 0.0;
      bool accepted = false;
      while (alpha >= s_.min_step) {
        std::optional<double> bound;
        if (feasible && has_tail_) bound = rejection_bound(cost, d0_base, d1_base, alpha);
        const bool ok_roll = forward(xs, us, fs, alpha, bound ? &*bound : nullptr, xs_try,
                                     us_try, cost_try);
        if (ok_roll && std::isfinite(cost_try)) {
          double dv = 0.0;
          if (!feasible) {
            for (int t = 0; t <= N; ++t) {
              state.difference(xs[t], xs_try[t], dx);
              dv += fs[t].dot(Vxx_[t] * dx);
            }
          }
          const double d0 = d0_base + dv, d1 = d1_base - 2.0 * dv;
          const double expected = alpha * (d0 + 0.5 * alpha * d1);
          const double actual = cost - cost_try;
          bool ok;
          if (expected >= 0) {
            ok = std::abs(d0) < 1e-12 || actual > s_.accept_step * expected;
          } else {
            ok = actual > s_.accept_neg_step * expected;
          }
          if (ok) {
            accepted = true;
            break;
          }
        }
        alpha *= s_.step_factor;
      }
      if (accepted) {
        std::swap(datas_, try_datas_);
        std::swap(terminal_data_, try_terminal_);
        xs = xs_try;
        us = us_try;
        gaps(xs, fs);
        max_gap = 0.0;
        for (const auto& f : fs) max_gap = std::max(max_gap, f.cwiseAbs().maxCoeff());
        feasible = feasible || alpha == 1.0 || max_gap < s_.gap_tolerance;
        if (feasible && max_gap < s_.gap_tolerance)
          for (auto& f : fs) f.setZero();
        cost = cost_try;
        need_diff = true;
      } else {
        need_diff = false;
      }
      reg = update_regularization(reg, alpha, accepted);
      const HistoryEntry entry{it, cost, stop, accepted ? alpha : 0.0, reg, max_gap};
      res.history.push_back(entry);
      if (s_.verbose)
        std::fprintf(stderr, "[fddp] iter %4d cost %.6e stop %.3e step %.4f reg %.1e gap %.1e\n",
                     it, cost, stop, entry.step, reg, max_gap);
      if (callback) callback(entry);
      if (reg > s_.reg_max) {
        status = "diverged";
        message = "regularisation exceeded its maximum";
        last_failure_knot_ = -1;
        last_failure_reason_ = "rejected steps";
        res.diagnostics = diverged(it);
        completed = false;
        break;
      }
    }
    if (completed) {
      it = s_.max_iterations;
      message = "no convergence within " + std::to_string(s_.max_iterations) + " iterations";
    }
  } catch (const NumericalFailure& err) {
    status = "numerical_failure";
    message = err.text;
    res.diagnostics = {true, it, err.knot, err.where, err.text, err.nonfinite};
  }
  if (status == "converged") message = STOP_CRITERION;
  res.status = status;
  res.message = message;
  res.xs = xs;
  res.us = us;
  res.iterations = it;
  res.cost = cost;
  res.stop = stop;
  res.max_gap = max_gap;
  finish();
  return res;
}

std::map<std::string, double> BoxFDDP::time_sweeps(const std::vector<Vec>& xs,
                                                   const std::vector<Vec>& us, double reg) {
  try_datas_.clear();
  for (const auto& knot : problem_.knots) try_datas_.push_back(knot->create_data());
  try_terminal_ = problem_.terminal->create_data();
  const int N = problem_.horizon();
  k_.assign(N, Vec());
  K_.assign(N, Mat());
  for (int t = 0; t < N; ++t) {
    k_[t] = Vec::Zero(problem_.knots[t]->nu);
    K_[t] = Mat::Zero(problem_.knots[t]->nu, problem_.knots[t]->ndx);
  }
  std::map<std::string, double> out;
  auto t0 = Clock::now();
  calc(xs, us, datas_, *terminal_data_);
  out["calc"] = seconds_since(t0);
  std::vector<Vec> fs;
  gaps(xs, fs);
  t0 = Clock::now();
  calc_diff(xs, us);
  out["calc_diff"] = seconds_since(t0);
  double dg, dq;
  t0 = Clock::now();
  backward(us, fs, reg, false, dg, dq);
  out["backward"] = seconds_since(t0);
  std::vector<Vec> xs_try, us_try;
  double cost;
  t0 = Clock::now();
  forward(xs, us, fs, 1.0, nullptr, xs_try, us_try, cost);
  out["forward"] = seconds_since(t0);
  return out;
}

}  // namespace wbto
