// Pinocchio's rigid-contact, free-flight and impulse dynamics with their derivatives, one
// translation unit each (they are the slow part of the build; the knots call them).
#pragma once

#include <pinocchio/algorithm/constrained-dynamics.hpp>

#include "problem.hpp"

namespace wbto {

using PinModel = pinocchio::Model;
using PinData = pinocchio::Data;
using ContactModels = std::vector<pinocchio::RigidConstraintModel,
                                  Eigen::aligned_allocator<pinocchio::RigidConstraintModel>>;
using ContactDatas = std::vector<pinocchio::RigidConstraintData,
                                 Eigen::aligned_allocator<pinocchio::RigidConstraintData>>;

// KKT contact dynamics: a (nv), forces (6 nc) in the sole frames
void contact_dynamics(const PinModel& model, PinData& data, const ContactModels& cms,
                      ContactDatas& cds, pinocchio::ProximalSettings& settings, const Vec& q,
                      const Vec& v, const Vec& tau, Vec& a, Vec& forces);
// their derivatives at the point of the last contact_dynamics: da_dx (nv, 2nv), da_dtau (nv, nv),
// df_dx (6nc, 2nv), df_dtau (6nc, nv)
void contact_dynamics_diff(const PinModel& model, PinData& data, const ContactModels& cms,
                           ContactDatas& cds, const pinocchio::ProximalSettings& settings,
                           Mat& da_dx, Mat& da_dtau, Mat& df_dx, Mat& df_dtau);
// free flight (ABA) and its derivatives: da_dx (nv, 2nv), Minv (nv, nv) symmetric
void free_dynamics(const PinModel& model, PinData& data, const Vec& q, const Vec& v,
                   const Vec& tau, Vec& a);
void free_dynamics_diff(const PinModel& model, PinData& data, const Vec& q, const Vec& v,
                        const Vec& tau, Mat& da_dx, Mat& minv);
// impact: v+ (nv), impulses (6 nc)
void impulse_dynamics(const PinModel& model, PinData& data, const ContactModels& cms,
                      ContactDatas& cds, const pinocchio::ProximalSettings& settings,
                      double restitution, const Vec& q, const Vec& v, Vec& v_plus, Vec& impulses);
// dvplus_dx (nv, 2nv) of v+ itself, dimpulse_dx (6nc, 2nv), on fresh buffers at (q, v)
void impulse_dynamics_diff(const PinModel& model, const ContactModels& cms,
                           const pinocchio::ProximalSettings& settings, double restitution,
                           const Vec& q, const Vec& v, Mat& dvplus_dx, Mat& dimpulse_dx);
// the buffers of a contact set: a fresh Data and constraint datas, initialised
void constraint_buffers(const PinModel& model, const ContactModels& cms, PinData& data,
                        ContactDatas& cds);

}  // namespace wbto
