// The wbc step (see wbc.hpp); the statements follow WholeBodyQPController.__call__ in
// wbto/simulation/wbc.py one by one, in the same order (Pinocchio's algorithms overwrite parts
// of each other's Data, e.g. jacobianCenterOfMass recomputes data.com[0]).
#include "wbc.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/spatial/explog.hpp>

namespace wbto {

namespace {
using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using RowMat3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
constexpr auto LWA = pinocchio::LOCAL_WORLD_ALIGNED;
constexpr auto LOCAL = pinocchio::LOCAL;

// H[cols, cols] += w A' A, g[cols] -= w A' b (Python: add)
template <typename A, typename B>
void add(RowMat& H, Vec& g, const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b,
         double w, int start, int size) {
  H.block(start, start, size, size).noalias() += w * (a.transpose() * a);
  g.segment(start, size).noalias() -= w * (a.transpose() * b);
}
}  // namespace

WbcStep::WbcStep(std::shared_ptr<const pinocchio::Model> model, std::array<WbcFoot, 2> feet,
                 const Vec& tau_max, const WbcSettings& settings, WbcReference reference,
                 const Vec& tau0)
    : model_(std::move(model)),
      data_(*model_),
      feet_(feet),
      tau_max_(tau_max),
      s_(settings),
      ref_(std::move(reference)),
      nv_(model_->nv),
      nu_(model_->nv - 6),
      tau_(tau0) {
  const Eigen::Index m = ref_.q.rows();
  auto check = [m](const RowMat& x, Eigen::Index cols, const char* what) {
    if (x.rows() != m || x.cols() != cols)
      throw std::invalid_argument(std::string("WbcStep: reference '") + what + "' has shape (" +
                                  std::to_string(x.rows()) + ", " + std::to_string(x.cols()) +
                                  "), expected (" + std::to_string(m) + ", " +
                                  std::to_string(cols) + ")");
  };
  check(ref_.q, model_->nq, "q");
  check(ref_.v, nv_, "v");
  check(ref_.a, nv_, "a");
  check(ref_.com, 9, "com");
  check(ref_.schedule, 2, "schedule");
  check(ref_.wrench, 12, "wrench");
  for (int j = 0; j < 2; ++j) {
    check(ref_.foot_translation[j], 3, "foot_translation");
    check(ref_.foot_rotation[j], 9, "foot_rotation");
    check(ref_.foot_vel[j], 6, "foot_vel");
    check(ref_.foot_acc[j], 6, "foot_acc");
  }
  if (tau_max_.size() != nu_ || tau_.size() != nu_)
    throw std::invalid_argument("WbcStep: tau_max and tau0 need nv - 6 entries");
  zero_ = Vec::Zero(nv_);
  for (int j = 0; j < 2; ++j) J_[j] = Mat::Zero(6, nv_);
}

WbcStep::Slot& WbcStep::slot(int nc) {
  Slot& sl = slots_[nc];
  if (!sl.qp) {
    const int n = nv_ + 6 * nc, n_eq = 6 + 6 * nc, n_in = nu_ + 11 * nc;
    sl.qp = std::make_unique<proxsuite::proxqp::dense::QP<double>>(n, n_eq, n_in);
    sl.qp->settings.eps_abs = s_.qp_eps;
    sl.qp->settings.eps_rel = 0.0;
    sl.qp->settings.max_iter = s_.qp_max_iter;
    sl.qp->settings.verbose = false;
    if (s_.qp_warm_start)
      sl.qp->settings.initial_guess =
          proxsuite::proxqp::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
    sl.H.resize(n, n);
    sl.g.resize(n);
    sl.A.resize(n_eq, n);
    sl.b.resize(n_eq);
    sl.C.resize(n_in, n);
    sl.lo.resize(n_in);
    sl.hi.resize(n_in);
  }
  return sl;
}

// one foot's 11 rows C w <= upper: friction pyramid, CoP in the sole, yaw torque, fz >= fz_min
void WbcStep::contact_rows(const WbcFoot& foot, Eigen::Ref<RowMat> C,
                           Eigen::Ref<Vec> upper) const {
  const double mu = s_.mu, sc = s_.cop_margin;
  const std::array<std::pair<int, double>, 5> bounds = {
      {{0, mu}, {1, mu}, {3, sc * foot.width / 2}, {4, sc * foot.length / 2},
       {5, mu * std::min(foot.length, foot.width) / 2}}};
  C.setZero();
  upper.setZero();
  int r = 0;
  for (const auto& [i, bound] : bounds)
    for (double sign : {1.0, -1.0}) {  // |w_i| <= bound fz
      C(r, i) = sign;
      C(r, 2) = -bound;
      ++r;
    }
  C(r, 2) = -1.0;
  upper(r) = -s_.fz_min;
}

const Vec& WbcStep::step(int k, const VecIn& q, const VecIn& v) {
  const pinocchio::Model& model = *model_;
  pinocchio::Data& data = data_;
  const int nv = nv_, nu = nu_;
  if (k < 0 || k >= ref_.q.rows()) throw std::out_of_range("WbcStep.step: sample out of range");
  if (q.size() != model.nq || v.size() != nv)
    throw std::invalid_argument("WbcStep.step: q or v has the wrong size");
  const auto t0 = Clock::now();
  // Python: computeJointJacobians(q), centerOfMass(q, v, 0), updateFramePlacements, crba,
  // nonLinearEffects, jacobianCenterOfMass(q, false). The same values with the forward
  // kinematics done once (each of those passes recomputes the same oMi from the same q) and
  // only the feet's frames placed (the only frames read)
  pinocchio::forwardKinematics(model, data, q, v, zero_);  // a = 0: the drifts
  pinocchio::computeJointJacobians(model, data);
  pinocchio::centerOfMass(model, data, pinocchio::ACCELERATION, true);
  for (const WbcFoot& foot : feet_) pinocchio::updateFramePlacement(model, data, foot.frame_id);
  pinocchio::crba(model, data, q);
  M_ = data.M;
  M_.triangularView<Eigen::StrictlyLower>() = M_.transpose();
  h_ = pinocchio::nonLinearEffects(model, data, q, v);
  const auto& Jcom = pinocchio::jacobianCenterOfMass(model, data, false);
  const Vec3 com = data.com[0], vcom = data.vcom[0], acom_drift = data.acom[0];

  std::array<int, 2> contact{};
  int nc = 0;
  for (int j = 0; j < 2; ++j)
    if (ref_.schedule(k, j) != 0.0 &&
        data.oMf[feet_[j].frame_id].translation()[2] < s_.touchdown_height)
      contact[nc++] = j;
  Slot& sl = slot(nc);
  RowMat& H = sl.H;
  Vec& g = sl.g;
  H.setZero();
  g.setZero();

  const auto cref = ref_.com.row(k);
  const Vec3 com_ref = cref.segment<3>(0).transpose(), vcom_ref = cref.segment<3>(3).transpose(),
             acom_ref = cref.segment<3>(6).transpose();
  Vec3 offset = Vec3::Zero();
  for (int i = 0; i < nc; ++i) {
    const int j = contact[i], fid = feet_[j].frame_id;
    J_[j].setZero();
    pinocchio::getFrameJacobian(model, data, fid, LOCAL, J_[j]);
    drift_[j] = pinocchio::getFrameClassicalAcceleration(model, data, fid, LOCAL).toVector();
    const Vec3 d = data.oMf[fid].translation() - ref_.foot_translation[j].row(k).transpose();
    offset.head<2>() += d.head<2>() / nc;
  }
  const bool stance = nc > 0;
  const auto qk = ref_.q.row(k), vk = ref_.v.row(k), ak = ref_.a.row(k);
  if (const WbcTask& t = s_.com; stance && t.weight > 0) {
    const Vec3 target = com_ref + (s_.anchor ? offset : Vec3::Zero());
    const Vec3 a_des = acom_ref + t.kp * (target - com) + t.kd * (vcom_ref - vcom);
    add(H, g, Jcom, a_des - acom_drift, t.weight, 0, nv);
  }
  if (const WbcTask& t = s_.base_orientation; stance && t.weight > 0) {
    const Mat3& R = data.oMi[1].rotation();
    Eigen::Vector4d c = qk.segment<4>(3).transpose();
    c /= c.norm();
    const Mat3 R_ref = Eigen::Quaterniond(c[3], c[0], c[1], c[2]).toRotationMatrix();
    const Vec3 err = pinocchio::log3((R_ref.transpose() * R).eval());  // base frame
    const Vec3 a_des = ak.segment<3>(3).transpose() - t.kp * err +
                       t.kd * (vk.segment<3>(3).transpose() - v.segment<3>(3));
    // A = [0 I 0] on a[3:6]: A'A = I there, A'b = a_des (exact, as numpy's products)
    H.block<3, 3>(3, 3).diagonal().array() += t.weight;
    g.segment<3>(3) -= t.weight * a_des;
  }
  if (const WbcTask& t = s_.posture; t.weight > 0) {
    const Vec a_des = ak.tail(nu).transpose() + t.kp * (qk.tail(nu).transpose() - q.tail(nu)) +
                      t.kd * (vk.tail(nu).transpose() - v.tail(nu));
    H.block(6, 6, nu, nu).diagonal().array() += t.weight;
    g.segment(6, nu) -= t.weight * a_des;
  }
  if (const WbcTask& t = nc ? s_.swing_foot : s_.flight_foot; nc < 2 && t.weight > 0) {
    for (int j = 0; j < 2; ++j) {
      if (nc == 1 && contact[0] == j) continue;
      const int fid = feet_[j].frame_id;
      Mat& J = J_[j];
      J.setZero();
      pinocchio::getFrameJacobian(model, data, fid, LWA, J);
      const Eigen::Matrix<double, 6, 1> drift =
          pinocchio::getFrameClassicalAcceleration(model, data, fid, LWA).toVector();
      const pinocchio::SE3& pose = data.oMf[fid];
      const Mat3 R_target = Eigen::Map<const RowMat3>(ref_.foot_rotation[j].row(k).data());
      Vec3 p_ref = ref_.foot_translation[j].row(k).transpose();
      Eigen::Matrix<double, 6, 1> v_ref = ref_.foot_vel[j].row(k).transpose();
      if (!nc) {  // flight: the foot's place relative to the CoM
        p_ref = com + (p_ref - com_ref);
        v_ref.head<3>() += vcom - vcom_ref;
      }
      Eigen::Matrix<double, 6, 1> err;
      err.head<3>() = p_ref - pose.translation();
      err.tail<3>() = pinocchio::log3((R_target * pose.rotation().transpose()).eval());
      const Eigen::Matrix<double, 6, 1> vel =
          pinocchio::getFrameVelocity(model, data, fid, LWA).toVector();
      const Eigen::Matrix<double, 6, 1> a_des =
          ref_.foot_acc[j].row(k).transpose() + t.kp * err + t.kd * (v_ref - vel);
      add(H, g, J, a_des - drift, t.weight, 0, nv);
    }
  }
  H.topLeftCorner(nv, nv).diagonal().array() += s_.regularization.weight;
  for (int i = 0; i < nc; ++i) {  // force: A = I on the wrench
    const int j = contact[i], c0 = nv + 6 * i;
    H.block<6, 6>(c0, c0).diagonal().array() += s_.force.weight;
    g.segment<6>(c0) -= s_.force.weight * ref_.wrench.row(k).segment<6>(6 * j).transpose();
  }

  RowMat& A = sl.A;
  Vec& b = sl.b;
  RowMat& C = sl.C;
  Vec& lo = sl.lo;
  Vec& hi = sl.hi;
  A.setZero();
  b.setZero();
  C.setZero();
  lo.setConstant(-1e20);
  hi.setZero();
  A.topLeftCorner(6, nv) = M_.topRows(6);
  b.head<6>() = -h_.head<6>();
  // torque rows: (M a + h - J_c' w)[6:]
  C.topLeftCorner(nu, nv) = M_.bottomRows(nu);
  lo.head(nu) = -tau_max_ - h_.tail(nu);
  hi.head(nu) = tau_max_ - h_.tail(nu);
  for (int i = 0; i < nc; ++i) {
    const int j = contact[i], c0 = nv + 6 * i, r0 = nu + 11 * i;
    const Mat& J = J_[j];
    A.block(0, c0, 6, 6) = -J.leftCols<6>().transpose();
    A.block(6 + 6 * i, 0, 6, nv) = J;
    b.segment<6>(6 + 6 * i) = -drift_[j] - s_.kd_contact * (J * v);
    C.block(0, c0, nu, 6) = -J.rightCols(nu).transpose();
    contact_rows(feet_[j], C.block(r0, c0, 11, 6), hi.segment(r0, 11));
  }
  auto& qp = *sl.qp;
  const auto t1 = Clock::now();
  if (sl.ready) {
    qp.update(H, g, A, b, C, lo, hi);
  } else {
    qp.init(H, g, A, b, C, lo, hi);
    sl.ready = true;
  }
  const auto t2 = Clock::now();
  qp.solve();
  const auto t3 = Clock::now();
  time_model += seconds(t0, t1);
  time_qp_setup += seconds(t1, t2);
  time_qp_solve += seconds(t2, t3);
  ++steps;
  qp_iterations += static_cast<int>(qp.results.info.iter);
  max_qp_iterations = std::max(max_qp_iterations, static_cast<int>(qp.results.info.iter));
  if (qp.results.info.status != proxsuite::proxqp::QPSolverOutput::PROXQP_SOLVED) {
    ++qp_failures;
    return tau_;
  }
  const Vec& z = qp.results.x;
  tau_ = M_.bottomRows(nu) * z.head(nv) + h_.tail(nu);
  for (int i = 0; i < nc; ++i)
    tau_ -= J_[contact[i]].rightCols(nu).transpose() * z.segment<6>(nv + 6 * i);
  has_last = true;
  last_a = z.head(nv);
  last_wrenches = z.tail(6 * nc);
  last_contact.assign(contact.begin(), contact.begin() + nc);
  return tau_;
}

}  // namespace wbto
