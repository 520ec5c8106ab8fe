#include <pinocchio/algorithm/impulse-dynamics-derivatives.hpp>
#include <pinocchio/algorithm/impulse-dynamics.hpp>

#include "dynamics.hpp"

namespace wbto {

namespace pin = pinocchio;

void impulse_dynamics(const PinModel& model, PinData& data, const ContactModels& cms,
                      ContactDatas& cds, const pin::ProximalSettings& settings,
                      double restitution, const Vec& q, const Vec& v, Vec& v_plus,
                      Vec& impulses) {
  v_plus = pin::impulseDynamics(model, data, q, v, cms, cds, restitution, settings);
  for (size_t i = 0; i < cds.size(); ++i)
    impulses.segment<6>(6 * static_cast<int>(i)) = cds[i].contact_force.toVector();
}

void impulse_dynamics_diff(const PinModel& model, const ContactModels& cms,
                           const pin::ProximalSettings& settings, double restitution,
                           const Vec& q, const Vec& v, Mat& dvplus_dx, Mat& dimpulse_dx) {
  // Pinocchio's impulse derivatives accumulate into work buffers of a reused Data (measured
  // in wbto/dynamics/impulse.py): fresh buffers at (q, v)
  const int nv = model.nv, nf = 6 * static_cast<int>(cms.size());
  PinData data(model);
  ContactDatas cds;
  constraint_buffers(model, cms, data, cds);
  Vec v_plus(nv), impulses(nf);
  impulse_dynamics(model, data, cms, cds, settings, restitution, q, v, v_plus, impulses);
  data.ddq_dq.setZero();
  data.ddq_dv.setZero();
  data.dlambda_dq.setZero();
  data.dlambda_dv.setZero();
  pin::computeImpulseDynamicsDerivatives(model, data, cms, cds, restitution, settings);
  dvplus_dx.resize(nv, 2 * nv);
  dvplus_dx << data.ddq_dq, data.ddq_dv;
  dvplus_dx.rightCols(nv).diagonal().array() += 1.0;  // Pinocchio's are of v+ - v-
  dimpulse_dx.resize(nf, 2 * nv);
  dimpulse_dx << data.dlambda_dq.topRows(nf), data.dlambda_dv.topRows(nf);
}

}  // namespace wbto
