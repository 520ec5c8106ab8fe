// Box-constrained feasibility-driven DDP: the compiled twin of wbto/solvers/fddp.py (same
// algorithm, same tests, same settings; tests/test_native_agreement.py holds them together).
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "problem.hpp"

namespace wbto {

struct FddpSettings {
  int max_iterations = 300;
  double stop_tolerance = 1e-9;
  double gap_tolerance = 1e-9;
  double reg_initial = 1e-9, reg_min = 1e-9, reg_max = 1e9;
  double reg_increase = 10.0, reg_decrease = 10.0;
  double step_factor = 0.5, min_step = 1e-3;
  double accept_step = 0.01, accept_neg_step = 2.0;
  double step_increase_reg = 0.01, step_decrease_reg = 0.5;
  bool verbose = true;
};

struct HistoryEntry {
  int iteration;
  double cost, stop, step, reg, max_gap;
};

// a numerical fault (wbto/solvers/faults.py): where, knot (-1: none), the non-finite names
struct Diagnostics {
  bool set = false;
  int iteration = 0;
  int knot = -1;
  std::string where, message;
  std::vector<std::string> nonfinite;
  bool has_trial = false;  // last_nonfinite_trial
  int trial_knot = 0;
  double trial_alpha = 0.0;
};

struct FddpResult {
  std::string status, message;
  std::vector<Vec> xs, us, k;
  std::vector<Mat> K;
  int iterations = 0;
  double cost = 0.0, stop = 0.0, max_gap = 0.0;
  std::map<std::string, double> timings;
  std::vector<HistoryEntry> history;
  Diagnostics diagnostics;
  int trials_cut = 0;
};

using IterationCallback = std::function<void(const HistoryEntry&)>;

class BoxFDDP {
 public:
  BoxFDDP(Problem problem, FddpSettings settings);
  // xs_init: N+1 states (empty: the rollout of the clamped controls); us_init: N controls
  FddpResult solve(const std::vector<Vec>& xs_init, const std::vector<Vec>& us_init,
                   const IterationCallback& callback = nullptr);
  // one sweep of each part at (xs, us), for the benchmarks: seconds of calc, calc_diff,
  // backward (at reg), forward (alpha = 1)
  std::map<std::string, double> time_sweeps(const std::vector<Vec>& xs,
                                            const std::vector<Vec>& us, double reg);
  const Problem& problem() const { return problem_; }

 private:
  using Datas = std::vector<std::unique_ptr<KnotData>>;
  double calc(const std::vector<Vec>& xs, const std::vector<Vec>& us, Datas& datas,
              KnotData& terminal);
  void gaps(const std::vector<Vec>& xs, std::vector<Vec>& fs) const;
  void calc_diff(const std::vector<Vec>& xs, const std::vector<Vec>& us);
  double backward(const std::vector<Vec>& us, const std::vector<Vec>& fs, double reg,
                  bool feasible, double& dg, double& dq);
  bool forward(const std::vector<Vec>& xs, const std::vector<Vec>& us,
               const std::vector<Vec>& fs, double alpha, const double* bound,
               std::vector<Vec>& xs_try, std::vector<Vec>& us_try, double& cost);
  std::optional<double> rejection_bound(double cost, double d0, double d1, double alpha) const;
  double update_regularization(double reg, double alpha, bool accepted) const;
  void rollout(const std::vector<Vec>& us, std::vector<Vec>& xs);

  Problem problem_;
  FddpSettings s_;
  Datas datas_, try_datas_;
  std::unique_ptr<KnotData> terminal_data_, try_terminal_;
  std::vector<Vec> Vx_, k_;
  std::vector<Mat> Vxx_, K_;
  std::vector<double> tail_;
  bool has_tail_ = false;
  std::map<std::string, double> timings_;
  int trials_cut_ = 0;
  int last_failure_knot_ = -1;
  std::string last_failure_reason_ = "rejected steps";
  bool has_trial_fault_ = false;
  int trial_knot_ = 0;
  double trial_alpha_ = 0.0;
};

// Python's NumericalFailure
struct NumericalFailure : std::runtime_error {
  NumericalFailure(std::string where_, int knot_, std::vector<std::string> names,
                   std::string message = "");
  std::string where;
  int knot;
  std::vector<std::string> nonfinite;
  std::string text;
};

}  // namespace wbto
