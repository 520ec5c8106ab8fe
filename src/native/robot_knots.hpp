// Knots of a robot problem (the C++ twins of wbto/problems/stages.py, wbto/dynamics and the
// residuals/costs of wbto/residuals and wbto/costs): rigid-contact (KKT) dynamics integrated by
// symplectic Euler, the touchdown impulse, the terminal knot; costs = residual + activation +
// weight, constraints = residual + box set. Everything here knows Pinocchio; the solvers do not.
#pragma once

#include "dynamics.hpp"

namespace wbto {


// x = (q, v) of a floating-base multibody, ndx = 2 nv
class MultibodyState : public StateSpace {
 public:
  explicit MultibodyState(std::shared_ptr<const PinModel> model);
  void integrate(const Vec& x, const Vec& dx, Vec& out) const override;
  void difference(const Vec& x0, const Vec& x1, Vec& out) const override;
  std::shared_ptr<const PinModel> model;
  int nq, nv;
  // free-flyer base followed by one-dof joints: x1 ⊖ x0 is q1 - q0 beyond the base's 6 rows
  bool euclidean_joints;
};

enum class ResidualType {
  State, Control, JointPosition, JointVelocity, Velocity, CoM, FramePlacement, FrameTranslation,
  WrenchLinear
};

// what a cost or a constraint measures; r (nr), Rx (nr, ndx), Ru (nr, nu)
struct ResidualSpec {
  ResidualType type = ResidualType::Control;
  int nr = 0;
  Vec reference;             // State: x_ref (nx); Control: u_ref (nu); CoM, FrameTranslation: (3)
  std::vector<int> indices;  // Velocity: indices into v
  int frame_id = -1;         // FramePlacement, FrameTranslation
  pinocchio::SE3 inv_ref = pinocchio::SE3::Identity();  // FramePlacement: oMref^-1
  int contact = -1;          // WrenchLinear: index of the contact in the knot's wrenches
  Mat A;                     // WrenchLinear: (nr, 6)
};

// 0.5 sum w_i r_i^2 (quadratic) or 0.5 sum w_i dist(r_i, [lower_i, upper_i])^2 (barrier)
struct Activation {
  bool barrier = false;
  Vec lower, upper, weights;
};

struct CostTerm {
  ResidualSpec residual;
  Activation activation;
  double weight = 1.0;
};

struct ConstraintTerm {
  ResidualSpec residual;
  Vec lower, upper;  // (nr)
  std::string kind;
};

struct Contact {
  int frame_id;
  pinocchio::SE3 placement;  // reference placement of the sole in the world
};

// what the residuals of one knot read
struct KnotContext {
  const PinModel* model;
  PinData* data;  // placements (calc) and joint Jacobians (calc_diff) at q
  const Vec* x;
  const Vec* u;
  const Vec* forces;  // (6 nc) contact wrenches (impulses at an impact)
  const Mat* df_dx;   // (6 nc, ndx)
  const Mat* df_du;   // (6 nc, nu)
};

// the costs of a knot, grouped by the structure of their residuals
class CostSum {
 public:
  CostSum(std::vector<CostTerm> terms, const MultibodyState& state, int nu, int ncontacts);
  double value(const KnotContext& ctx) const;
  // Gauss-Newton derivatives of scale * sum into Lx, Lxx (and with_u: Lu, Luu, Lxu)
  void accumulate(const KnotContext& ctx, KnotData& d, double scale, bool with_u) const;
  bool nonnegative = true;
  bool needs_com = false, needs_frames = false;

 private:
  std::vector<CostTerm> terms_;
  int nq_, nv_, ndx_, nu_, nc_;
  bool euclidean_;
  std::shared_ptr<const PinModel> model_;
  std::shared_ptr<const MultibodyState> state_;
};

class RobotKnotData : public KnotData {
 public:
  RobotKnotData(const PinModel& model, int nx, int ndx, int nu, int nc, int ncontacts,
                const ContactModels& cms);
  void reset_buffers(const PinModel& model, const ContactModels& cms);
  PinData pin;
  ContactDatas cds;
  // Pinocchio's proximal solver settings (1e-12, 1e-12, mu 0, one iteration), as wbto/dynamics
  pinocchio::ProximalSettings settings{1e-12, 1e-12, 0.0, 1};
  Vec tau, a, v_next, forces, dx_work;
  Mat da_dx, da_du, df_dx, df_du;
};

class RobotKnot : public Knot {
 public:
  enum Kind { ContactKind, ImpulseKind, TerminalKind };
  RobotKnot(Kind kind, std::shared_ptr<const MultibodyState> state, std::vector<Contact> contacts,
            double alpha, double beta, double restitution, double dt, std::vector<CostTerm> costs,
            std::vector<ConstraintTerm> constraints, const Vec& u_lower, const Vec& u_upper);
  std::unique_ptr<KnotData> create_data() const override;
  void calc(KnotData& data, const Vec& x, const Vec& u) const override;
  void calc_diff(KnotData& data, const Vec& x, const Vec& u) const override;
  Kind kind;
  double dt;

 private:
  void constraint_values(const KnotContext& ctx, KnotData& d) const;
  void constraint_jacobians(const KnotContext& ctx, KnotData& d) const;
  KnotContext context(RobotKnotData& d, const Vec& x, const Vec& u) const;
  std::shared_ptr<const MultibodyState> state_;
  const PinModel& model_;
  ContactModels cms_;
  double restitution_;
  CostSum costs_;
  std::vector<ConstraintTerm> constraints_;
  int ncontacts_;
  // frame placements / joint Jacobians are read by a cost or constraint of this knot
  bool needs_frames_ = false;
};

// residual value and dense Jacobians (the readable form; constraints use it)
void residual_value(const ResidualSpec& r, const KnotContext& ctx, const MultibodyState& state,
                    Eigen::Ref<Vec> out);
void residual_jacobians(const ResidualSpec& r, const KnotContext& ctx,
                        const MultibodyState& state, Eigen::Ref<Mat> Rx, Eigen::Ref<Mat> Ru);

}  // namespace wbto
