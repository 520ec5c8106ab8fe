// The wbc controller's 1 ms step in C++: the twin of WholeBodyQPController.__call__ in
// wbto/simulation/wbc.py (the readable reference; its docstring has the QP). From the measured
// (q, v) at sample k to the joint torques: Pinocchio kinematics and dynamics, the tasks, the
// contact schedule, one dense ProxQP solve (the plain scalar dense::QP<double>, as the Python
// pins proxsuite's scalar build), the torques of the previous step when ProxQP fails.
#pragma once

#include <array>
#include <memory>

#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <proxsuite/proxqp/dense/dense.hpp>

#include "problem.hpp"

namespace wbto {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// weight, kp (1/s^2), kd (1/s) of one task (Python: _task)
struct WbcTask {
  double weight = 0.0, kp = 0.0, kd = 0.0;
};

struct WbcSettings {
  WbcTask com, base_orientation, posture, swing_foot, flight_foot, force, regularization;
  double mu = 0.0;  // friction_margin mu / sqrt(2)
  double cop_margin = 0.9, fz_min = 5.0, kd_contact = 10.0, touchdown_height = 0.005;
  bool anchor = true;
  double qp_eps = 1e-8;
  int qp_max_iter = 1000;
  bool qp_warm_start = true;  // ProxQP WARM_START_WITH_PREVIOUS_RESULT
};

// the per-sample references (M rows) that the Python class computes at construction
struct WbcReference {
  RowMat q, v, a;     // (M, nq), (M, nv), (M, nv)
  RowMat com;         // (M, 9): CoM position, velocity, acceleration
  RowMat schedule;    // (M, 2): planned contact (1) of the (left, right) foot
  RowMat wrench;      // (M, 12): planned sole wrenches, left then right
  std::array<RowMat, 2> foot_translation;  // (M, 3) per foot
  std::array<RowMat, 2> foot_rotation;     // (M, 9) per foot, row-major R
  std::array<RowMat, 2> foot_vel, foot_acc;  // (M, 6), LOCAL_WORLD_ALIGNED
};

struct WbcFoot {
  int frame_id;
  double length, width;
};

class WbcStep {
 public:
  WbcStep(std::shared_ptr<const pinocchio::Model> model, std::array<WbcFoot, 2> feet,
          const Vec& tau_max, const WbcSettings& settings, WbcReference reference,
          const Vec& tau0);
  // the torques (nu) for sample k and the measured Pinocchio state
  using VecIn = Eigen::Ref<const Vec>;
  const Vec& step(int k, const VecIn& q, const VecIn& v);

  int steps = 0, qp_failures = 0, max_qp_iterations = 0, qp_iterations = 0;
  // seconds spent in the step: Pinocchio + building the QP, ProxQP's update/init, its solve
  double time_model = 0.0, time_qp_setup = 0.0, time_qp_solve = 0.0;
  // the last solved step (has_last): accelerations (nv), the feet in contact (0 left, 1 right)
  // and their sole wrenches (6 per foot, sole frame); its torques are tau() then
  bool has_last = false;
  Vec last_a, last_wrenches;
  std::vector<int> last_contact;
  const Vec& tau() const { return tau_; }

 private:
  struct Slot {  // one QP per number of feet in contact (Python: _qps by size)
    std::unique_ptr<proxsuite::proxqp::dense::QP<double>> qp;
    bool ready = false;
    RowMat H, A, C;
    Vec g, b, lo, hi;
  };
  void contact_rows(const WbcFoot& foot, Eigen::Ref<RowMat> C, Eigen::Ref<Vec> upper) const;
  Slot& slot(int nc);

  std::shared_ptr<const pinocchio::Model> model_;
  pinocchio::Data data_;
  std::array<WbcFoot, 2> feet_;
  Vec tau_max_;
  WbcSettings s_;
  WbcReference ref_;
  int nv_, nu_;
  Vec tau_;  // the returned torques: the last solved, or kept after a failed QP
  std::array<Slot, 3> slots_;
  // work buffers
  Vec zero_, h_;
  RowMat M_;
  std::array<Mat, 2> J_;  // per foot, (6, nv)
  std::array<Vec, 2> drift_;
};

}  // namespace wbto
