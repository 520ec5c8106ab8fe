#include <pinocchio/algorithm/aba-derivatives.hpp>
#include <pinocchio/algorithm/aba.hpp>

#include "dynamics.hpp"

namespace wbto {

namespace pin = pinocchio;

void free_dynamics(const PinModel& model, PinData& data, const Vec& q, const Vec& v,
                   const Vec& tau, Vec& a) {
  a = pin::aba(model, data, q, v, tau);
}

void free_dynamics_diff(const PinModel& model, PinData& data, const Vec& q, const Vec& v,
                        const Vec& tau, Mat& da_dx, Mat& minv) {
  const int nv = model.nv;
  data.ddq_dq.setZero();
  data.ddq_dv.setZero();
  data.Minv.setZero();
  pin::computeABADerivatives(model, data, q, v, tau);
  da_dx.resize(nv, 2 * nv);
  da_dx << data.ddq_dq, data.ddq_dv;
  // the upper triangle of Minv is filled
  minv = data.Minv.triangularView<Eigen::Upper>();
  minv.triangularView<Eigen::StrictlyLower>() = minv.transpose();
}

}  // namespace wbto
