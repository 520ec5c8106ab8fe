#include "robot_knots.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/spatial/explog.hpp>

namespace wbto {

namespace pin = pinocchio;

// ----- state ------------------------------------------------------------------------------
MultibodyState::MultibodyState(std::shared_ptr<const PinModel> m) : model(std::move(m)) {
  nq = model->nq;
  nv = model->nv;
  nx = nq + nv;
  ndx = 2 * nv;
  euclidean_joints = model->njoints >= 2 && model->joints[1].shortname() == "JointModelFreeFlyer";
  for (int j = 2; j < model->njoints && euclidean_joints; ++j)
    euclidean_joints = model->joints[j].nq() == 1 && model->joints[j].nv() == 1;
}

void MultibodyState::integrate(const Vec& x, const Vec& dx, Vec& out) const {
  out.resize(nx);
  Vec q(nq);
  pin::integrate(*model, x.head(nq), dx.head(nv), q);
  out.head(nq) = q;
  out.tail(nv) = x.tail(nv) + dx.tail(nv);
}

void MultibodyState::difference(const Vec& x0, const Vec& x1, Vec& out) const {
  out.resize(ndx);
  Vec dq(nv);
  pin::difference(*model, x0.head(nq), x1.head(nq), dq);
  out.head(nv) = dq;
  out.tail(nv) = x1.tail(nv) - x0.tail(nv);
}

// ----- residuals ----------------------------------------------------------------------------
namespace {

void activation_derivatives(const Activation& act, double weight, const Vec& r, Vec& g, Vec& h) {
  if (act.barrier) {
    g.resize(r.size());
    h.resize(r.size());
    for (int i = 0; i < r.size(); ++i) {
      const double e = std::max(r[i] - act.upper[i], 0.0) + std::min(r[i] - act.lower[i], 0.0);
      g[i] = weight * act.weights[i] * e;
      h[i] = e != 0.0 ? weight * act.weights[i] : 0.0;
    }
  } else {
    g = weight * act.weights.cwiseProduct(r);
    h = weight * act.weights;
  }
}

double activation_value(const Activation& act, const Vec& r) {
  if (act.barrier) {
    double s = 0.0;
    for (int i = 0; i < r.size(); ++i) {
      const double e = std::max(r[i] - act.upper[i], 0.0) + std::min(r[i] - act.lower[i], 0.0);
      s += act.weights[i] * e * e;
    }
    return 0.5 * s;
  }
  return 0.5 * act.weights.dot(r.cwiseProduct(r));
}

}  // namespace

void residual_value(const ResidualSpec& r, const KnotContext& ctx, const MultibodyState& state,
                    Eigen::Ref<Vec> out) {
  const int nq = state.nq, nv = state.nv;
  const Vec& x = *ctx.x;
  switch (r.type) {
    case ResidualType::State: {
      Vec d;
      state.difference(r.reference, x, d);
      out = d;
      break;
    }
    case ResidualType::Control:
      out = *ctx.u - r.reference;
      break;
    case ResidualType::JointPosition:
      out = x.segment(7, nq - 7);
      break;
    case ResidualType::JointVelocity:
      out = x.segment(nq + 6, nv - 6);
      break;
    case ResidualType::Velocity:
      for (int i = 0; i < r.nr; ++i) out[i] = x[nq + r.indices[i]];
      break;
    case ResidualType::CoM:
      out = pin::centerOfMass(*ctx.model, *ctx.data, x.head(nq), false) - r.reference;
      break;
    case ResidualType::FramePlacement:
      out = pin::log6(r.inv_ref * ctx.data->oMf[r.frame_id]).toVector();
      break;
    case ResidualType::FrameTranslation:
      out = ctx.data->oMf[r.frame_id].translation() - r.reference;
      break;
    case ResidualType::WrenchLinear:
      out = r.A * ctx.forces->segment<6>(6 * r.contact);
      break;
  }
}

void residual_jacobians(const ResidualSpec& r, const KnotContext& ctx,
                        const MultibodyState& state, Eigen::Ref<Mat> Rx, Eigen::Ref<Mat> Ru) {
  const int nq = state.nq, nv = state.nv;
  Rx.setZero();
  Ru.setZero();
  switch (r.type) {
    case ResidualType::State: {
      Mat J = Mat::Zero(nv, nv);
      pin::dDifference(*state.model, r.reference.head(nq), ctx.x->head(nq), J, pin::ARG1);
      Rx.topLeftCorner(nv, nv) = J;
      Rx.bottomRightCorner(nv, nv).setIdentity();
      break;
    }
    case ResidualType::Control:
      Ru.setIdentity();
      break;
    case ResidualType::JointPosition:
      Rx.block(0, 6, nv - 6, nv - 6).setIdentity();
      break;
    case ResidualType::JointVelocity:
      Rx.block(0, nv + 6, nv - 6, nv - 6).setIdentity();
      break;
    case ResidualType::Velocity:
      for (int i = 0; i < r.nr; ++i) Rx(i, nv + r.indices[i]) = 1.0;
      break;
    case ResidualType::CoM:
      Rx.leftCols(nv) = pin::jacobianCenterOfMass(*ctx.model, *ctx.data, ctx.x->head(nq), false);
      break;
    case ResidualType::FramePlacement: {
      const pin::SE3 rMf = r.inv_ref * ctx.data->oMf[r.frame_id];
      Mat J = Mat::Zero(6, nv);
      pin::getFrameJacobian(*ctx.model, *ctx.data, r.frame_id, pin::LOCAL, J);
      Eigen::Matrix<double, 6, 6> Jl;
      pin::Jlog6(rMf, Jl);
      Rx.leftCols(nv) = Jl * J;
      break;
    }
    case ResidualType::FrameTranslation: {
      Mat J = Mat::Zero(6, nv);
      pin::getFrameJacobian(*ctx.model, *ctx.data, r.frame_id, pin::LOCAL_WORLD_ALIGNED, J);
      Rx.leftCols(nv) = J.topRows<3>();
      break;
    }
    case ResidualType::WrenchLinear:
      Rx = r.A * ctx.df_dx->middleRows<6>(6 * r.contact);
      if (Ru.cols()) Ru = r.A * ctx.df_du->middleRows<6>(6 * r.contact);
      break;
  }
}

// ----- costs ----------------------------------------------------------------------------------
CostSum::CostSum(std::vector<CostTerm> terms, const MultibodyState& state, int nu, int ncontacts)
    : terms_(std::move(terms)), nq_(state.nq), nv_(state.nv), ndx_(state.ndx), nu_(nu),
      nc_(ncontacts), euclidean_(state.euclidean_joints), model_(state.model),
      state_(std::make_shared<MultibodyState>(state.model)) {
  for (const auto& t : terms_) {
    nonnegative = nonnegative && t.weight >= 0.0 && (t.activation.weights.array() >= 0.0).all();
    needs_com = needs_com || t.residual.type == ResidualType::CoM;
    needs_frames = needs_frames || t.residual.type == ResidualType::FramePlacement ||
                   t.residual.type == ResidualType::FrameTranslation;
  }
}

double CostSum::value(const KnotContext& ctx) const {
  double total = 0.0;
  Vec r;
  for (const auto& t : terms_) {
    r.resize(t.residual.nr);
    residual_value(t.residual, ctx, *state_, r);
    total += t.weight * activation_value(t.activation, r);
  }
  return total;
}

void CostSum::accumulate(const KnotContext& ctx, KnotData& d, double scale, bool with_u) const {
  const int nv = nv_, ndx = ndx_, nu = with_u ? nu_ : 0;
  Vec Lx = Vec::Zero(ndx), Lu = Vec::Zero(nu), hd = Vec::Zero(ndx), hu = Vec::Zero(nu);
  Mat Lxx = Mat::Zero(ndx, ndx), Luu = Mat::Zero(nu, nu), Lxu = Mat::Zero(ndx, nu);
  Vec gw = Vec::Zero(6 * nc_);
  Mat Hw = Mat::Zero(6 * nc_, 6 * nc_);
  bool any_wrench = false;
  Vec r, g, h;
  Mat Jq;
  for (const auto& t : terms_) {
    const ResidualSpec& res = t.residual;
    r.resize(res.nr);
    residual_value(res, ctx, *state_, r);
    activation_derivatives(t.activation, t.weight, r, g, h);
    switch (res.type) {
      case ResidualType::State: {
        if (euclidean_) {
          Mat J = Mat::Zero(nv, nv);
          pin::dDifference(*model_, res.reference.head(nq_), ctx.x->head(nq_), J, pin::ARG1);
          const Eigen::Matrix<double, 6, 6> J6 = J.topLeftCorner<6, 6>();
          Lx.head<6>() += J6.transpose() * g.head<6>();
          Lx.tail(ndx - 6) += g.tail(ndx - 6);
          Lxx.topLeftCorner<6, 6>() += J6.transpose() * h.head<6>().asDiagonal() * J6;
          hd.tail(ndx - 6) += h.tail(ndx - 6);
        } else {
          Mat J = Mat::Zero(nv, nv);
          pin::dDifference(*model_, res.reference.head(nq_), ctx.x->head(nq_), J, pin::ARG1);
          Lx.head(nv) += J.transpose() * g.head(nv);
          Lx.tail(nv) += g.tail(nv);
          Lxx.topLeftCorner(nv, nv) += J.transpose() * h.head(nv).asDiagonal() * J;
          hd.tail(nv) += h.tail(nv);
        }
        break;
      }
      case ResidualType::Control:
        if (nu) {
          Lu += g;
          hu += h;
        }
        break;
      case ResidualType::JointPosition:
        Lx.segment(6, nv - 6) += g;
        hd.segment(6, nv - 6) += h;
        break;
      case ResidualType::JointVelocity:
        Lx.segment(nv + 6, nv - 6) += g;
        hd.segment(nv + 6, nv - 6) += h;
        break;
      case ResidualType::Velocity:
        for (int i = 0; i < res.nr; ++i) {
          Lx[nv + res.indices[i]] += g[i];
          hd[nv + res.indices[i]] += h[i];
        }
        break;
      case ResidualType::CoM:
      case ResidualType::FramePlacement:
      case ResidualType::FrameTranslation: {
        Mat Rx = Mat::Zero(res.nr, ndx), Ru(res.nr, 0);
        residual_jacobians(res, ctx, *state_, Rx, Ru);
        Jq = Rx.leftCols(nv);
        Lx.head(nv).noalias() += Jq.transpose() * g;
        Lxx.topLeftCorner(nv, nv).noalias() += Jq.transpose() * h.asDiagonal() * Jq;
        break;
      }
      case ResidualType::WrenchLinear: {
        any_wrench = true;
        const int c = 6 * res.contact;
        gw.segment<6>(c).noalias() += res.A.transpose() * g;
        Hw.block<6, 6>(c, c).noalias() += res.A.transpose() * h.asDiagonal() * res.A;
        break;
      }
    }
  }
  Lxx.diagonal() += hd;
  if (nu) Luu.diagonal() += hu;
  if (any_wrench) {
    const Mat& Fx = *ctx.df_dx;
    const Mat HWx = Hw * Fx;
    Lx.noalias() += Fx.transpose() * gw;
    Lxx.noalias() += Fx.transpose() * HWx;
    if (nu) {
      const Mat& Fu = *ctx.df_du;
      const Mat HWu = Hw * Fu;
      Lu.noalias() += Fu.transpose() * gw;
      Luu.noalias() += Fu.transpose() * HWu;
      Lxu.noalias() += Fx.transpose() * HWu;
    }
  }
  d.Lx = scale * Lx;
  d.Lxx = scale * Lxx;
  if (with_u) {
    d.Lu = scale * Lu;
    d.Luu = scale * Luu;
    d.Lxu = scale * Lxu;
  }
}

// ----- knots ----------------------------------------------------------------------------------
RobotKnotData::RobotKnotData(const PinModel& model, int nx, int ndx, int nu, int nc,
                             int ncontacts, const ContactModels& cms)
    : KnotData(nx, ndx, nu, nc), pin(model) {
  const int nv = model.nv;
  tau = Vec::Zero(nv);
  a = Vec::Zero(nv);
  v_next = Vec::Zero(nv);
  forces = Vec::Zero(6 * ncontacts);
  da_dx = Mat::Zero(nv, 2 * nv);
  da_du = Mat::Zero(nv, nu);
  df_dx = Mat::Zero(6 * ncontacts, 2 * nv);
  df_du = Mat::Zero(6 * ncontacts, nu);
  reset_buffers(model, cms);
}

void RobotKnotData::reset_buffers(const PinModel& model, const ContactModels& cms) {
  constraint_buffers(model, cms, pin, cds);
}

RobotKnot::RobotKnot(Kind kind_, std::shared_ptr<const MultibodyState> state,
                     std::vector<Contact> contacts, double alpha, double beta,
                     double restitution, double dt_, std::vector<CostTerm> costs,
                     std::vector<ConstraintTerm> constraints, const Vec& lower, const Vec& upper)
    : kind(kind_), dt(dt_), state_(std::move(state)), model_(*state_->model),
      restitution_(restitution),
      costs_(std::move(costs), *state_, kind_ == ContactKind ? state_->nv - 6 : 0,
             static_cast<int>(contacts.size())),
      constraints_(std::move(constraints)), ncontacts_(static_cast<int>(contacts.size())) {
  nx = state_->nx;
  ndx = state_->ndx;
  nu = kind == ContactKind ? state_->nv - 6 : 0;
  terminal = kind == TerminalKind;
  const bool gains = kind == ContactKind;
  for (const auto& c : contacts) {
    const auto& frame = model_.frames[c.frame_id];
    pin::RigidConstraintModel cm(pin::CONTACT_6D, model_, frame.parentJoint, frame.placement, 0,
                                 c.placement, pin::LOCAL);
    cm.baumgarte_corrector_parameters().Kp = gains ? alpha : 0.0;
    cm.baumgarte_corrector_parameters().Kd = gains ? beta : 0.0;
    cms_.push_back(cm);
  }
  u_lower = nu ? lower : Vec(0);
  u_upper = nu ? upper : Vec(0);
  nc = 0;
  for (const auto& c : constraints_) nc += c.residual.nr;
  g_lower.resize(nc);
  g_upper.resize(nc);
  int row = 0;
  for (const auto& c : constraints_) {
    g_lower.segment(row, c.residual.nr) = c.lower;
    g_upper.segment(row, c.residual.nr) = c.upper;
    for (int i = 0; i < c.residual.nr; ++i) g_kinds.push_back(c.kind);
    row += c.residual.nr;
  }
  nonnegative_cost = costs_.nonnegative && (kind != ContactKind || dt >= 0.0);
  needs_frames_ = costs_.needs_frames;
  for (const auto& c : constraints_)
    needs_frames_ = needs_frames_ || c.residual.type == ResidualType::FramePlacement ||
                    c.residual.type == ResidualType::FrameTranslation;
}

std::unique_ptr<KnotData> RobotKnot::create_data() const {
  return std::make_unique<RobotKnotData>(model_, nx, ndx, nu, nc, ncontacts_, cms_);
}

KnotContext RobotKnot::context(RobotKnotData& d, const Vec& x, const Vec& u) const {
  return KnotContext{&model_, &d.pin, &x, &u, &d.forces, &d.df_dx, &d.df_du};
}

void RobotKnot::constraint_values(const KnotContext& ctx, KnotData& d) const {
  int row = 0;
  for (const auto& c : constraints_) {
    residual_value(c.residual, ctx, *state_, d.g.segment(row, c.residual.nr));
    row += c.residual.nr;
  }
}

void RobotKnot::constraint_jacobians(const KnotContext& ctx, KnotData& d) const {
  int row = 0;
  for (const auto& c : constraints_) {
    const int nr = c.residual.nr;
    Mat Rx(nr, ndx), Ru(nr, nu);
    residual_jacobians(c.residual, ctx, *state_, Rx, Ru);
    d.Gx.middleRows(row, nr) = Rx;
    if (nu) d.Gu.middleRows(row, nr) = Ru;
    row += nr;
  }
}

void RobotKnot::calc(KnotData& data, const Vec& x, const Vec& u) const {
  auto& d = static_cast<RobotKnotData&>(data);
  const int nq = state_->nq, nv = state_->nv;
  const auto q = x.head(nq);
  const auto v = x.tail(nv);
  if (kind == ContactKind) {
    d.tau.tail(nu) = u;
    if (ncontacts_) {
      contact_dynamics(model_, d.pin, cms_, d.cds, d.settings, q, v, d.tau, d.a, d.forces);
    } else {
      free_dynamics(model_, d.pin, q, v, d.tau, d.a);
    }
    d.v_next = v + d.a * dt;
    Vec qn(nq);
    pin::integrate(model_, q, d.v_next * dt, qn);
    d.xnext.head(nq) = qn;
    d.xnext.tail(nv) = d.v_next;
  } else if (kind == ImpulseKind) {
    Vec vplus(nv);
    impulse_dynamics(model_, d.pin, cms_, d.cds, d.settings, restitution_, q, v, vplus,
                     d.forces);
    d.xnext.head(nq) = q;
    d.xnext.tail(nv) = vplus;
  }
  // frame placements only where a term reads them (the Python reference computes them at every
  // knot: the same values); the contact dynamics have placed the joints at q already
  if (needs_frames_) {
    if (kind == ContactKind && ncontacts_) {
      pin::updateFramePlacements(model_, d.pin);
    } else {
      pin::framesForwardKinematics(model_, d.pin, q);
    }
  }
  const Vec none;
  const KnotContext ctx = context(d, x, nu ? u : none);
  const double sum = costs_.value(ctx);
  d.cost = kind == ContactKind ? dt * sum : sum;
  if (nc) constraint_values(ctx, d);
}

void RobotKnot::calc_diff(KnotData& data, const Vec& x, const Vec& u) const {
  auto& d = static_cast<RobotKnotData&>(data);
  const int nq = state_->nq, nv = state_->nv;
  const auto q = x.head(nq);
  const auto v = x.tail(nv);
  if (kind == ContactKind) {
    if (ncontacts_) {
      Mat da_dtau, df_dtau;
      contact_dynamics_diff(model_, d.pin, cms_, d.cds, d.settings, d.da_dx, da_dtau, d.df_dx,
                            df_dtau);
      d.da_du = da_dtau.rightCols(nu);
      d.df_du = df_dtau.rightCols(nu);
    } else {
      Mat minv;
      free_dynamics_diff(model_, d.pin, q, v, d.tau, d.da_dx, minv);
      d.da_du = minv.rightCols(nu);
    }
    Mat dvn_dx = dt * d.da_dx;
    dvn_dx.rightCols(nv).diagonal().array() += 1.0;
    const Mat dvn_du = dt * d.da_du;
    const Vec step = d.v_next * dt;
    Mat Jq = Mat::Zero(nv, nv), Jv = Mat::Zero(nv, nv);  // Pinocchio writes the joint blocks only
    pin::dIntegrate(model_, q, step, Jq, pin::ARG0);
    pin::dIntegrate(model_, q, step, Jv, pin::ARG1);
    const Mat dtJv = dt * Jv;
    d.Fx.topRows(nv).noalias() = dtJv * dvn_dx;
    d.Fx.topLeftCorner(nv, nv) += Jq;
    d.Fx.bottomRows(nv) = dvn_dx;
    d.Fu.topRows(nv).noalias() = dtJv * dvn_du;
    d.Fu.bottomRows(nv) = dvn_du;
  } else if (kind == ImpulseKind) {
    Mat dvplus_dx;
    impulse_dynamics_diff(model_, cms_, d.settings, restitution_, q, v, dvplus_dx, d.df_dx);
    d.Fx.setZero();
    d.Fx.topLeftCorner(nv, nv).setIdentity();
    d.Fx.bottomRows(nv) = dvplus_dx;
  }
  if (needs_frames_) {  // the frame Jacobians of the placement terms (the CoM's has its own)
    pin::computeJointJacobians(model_, d.pin, q);
    pin::updateFramePlacements(model_, d.pin);
  }
  const Vec none;
  const KnotContext ctx = context(d, x, nu ? u : none);
  costs_.accumulate(ctx, d, kind == ContactKind ? dt : 1.0, nu > 0);
  if (nc) constraint_jacobians(ctx, d);
}

}  // namespace wbto
