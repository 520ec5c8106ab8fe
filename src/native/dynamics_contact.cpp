#include <pinocchio/algorithm/constrained-dynamics-derivatives.hpp>

#include "dynamics.hpp"

namespace wbto {

namespace pin = pinocchio;

void constraint_buffers(const PinModel& model, const ContactModels& cms, PinData& data,
                        ContactDatas& cds) {
  data = PinData(model);
  cds.clear();
  for (const auto& cm : cms) cds.push_back(cm.createData());
  if (!cms.empty()) pin::initConstraintDynamics(model, data, cms, cds);
}

void contact_dynamics(const PinModel& model, PinData& data, const ContactModels& cms,
                      ContactDatas& cds, pin::ProximalSettings& settings, const Vec& q,
                      const Vec& v, const Vec& tau, Vec& a, Vec& forces) {
  a = pin::constraintDynamics(model, data, q, v, tau, cms, cds, settings);
  for (size_t i = 0; i < cds.size(); ++i)
    forces.segment<6>(6 * static_cast<int>(i)) = cds[i].contact_force.toVector();
}

void contact_dynamics_diff(const PinModel& model, PinData& data, const ContactModels& cms,
                           ContactDatas& cds, const pin::ProximalSettings& settings, Mat& da_dx,
                           Mat& da_dtau, Mat& df_dx, Mat& df_dtau) {
  // on zeroed outputs, as the Python binding allocates them
  const int nv = model.nv, nf = 6 * static_cast<int>(cms.size());
  Mat ddq_dq = Mat::Zero(nv, nv), ddq_dv = Mat::Zero(nv, nv);
  Mat dl_dq = Mat::Zero(nf, nv), dl_dv = Mat::Zero(nf, nv);
  da_dtau.setZero(nv, nv);
  df_dtau.setZero(nf, nv);
  pin::computeConstraintDynamicsDerivatives(model, data, cms, cds, settings, ddq_dq, ddq_dv,
                                            da_dtau, dl_dq, dl_dv, df_dtau);
  da_dx.resize(nv, 2 * nv);
  da_dx << ddq_dq, ddq_dv;
  df_dx.resize(nf, 2 * nv);
  df_dx << dl_dq, dl_dv;
}

}  // namespace wbto
