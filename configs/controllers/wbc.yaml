# Whole-body QP stabilizer (wbto.simulation.wbc): at every 1 ms step one ProxQP solve in the
# accelerations and the sole wrenches of the feet in contact, with the floating-base rows of the
# dynamics and the feet-in-contact as equalities, friction pyramid, CoP inside the sole and the
# torque limits as inequalities; tau = (M a + h - J_c' w)[6:]. Tasks: a weighted least-squares
# sum of desired accelerations from PD laws on the plan (kp in 1/s^2, kd in 1/s; kd defaults to
# 2 sqrt(kp), critical damping). Values: choose (tuned on the jumps, see docs/validation.md).
name: wbc
kind: wbc
backend: native               # the step in the compiled core (wbto._native) or the Python reference (python)
damping: explicit             # the QP computes the whole torque (no actuator-side PD)
clip_to_torque_limits: true   # MuJoCo clips too (the QP already keeps the limits)
friction_margin: 0.9          # mu' = margin mu / sqrt(2): pyramid inside the Coulomb cone
cop_margin: 0.9               # CoP within this fraction of the sole half-length / half-width
min_normal_force: 5.0         # N, per foot in contact
contact_damping: 10.0         # 1/s, feet in contact: J_c a + dJ_c v = -contact_damping J_c v
touchdown_height: 0.005       # m, a planned contact counts once the sole is this close to z = 0
anchor_to_feet: true          # CoM reference moved with the measured feet in contact (x, y)
qp_warm_start: true           # each step's QP starts from the last solution of its contact set (ProxQP warm start)
accelerations: knots          # reference accelerations: the plan's own per knot (knots) or the spline's (spline)
tasks:
  com: {weight: 10.0, kp: 100.0}
  base_orientation: {weight: 10.0, kp: 100.0}
  posture: {weight: 0.1, kp: 400.0}
  swing_foot: {weight: 10.0, kp: 400.0}
  flight_foot: {weight: 10.0, kp: 400.0}
  force: {weight: 1.0e-5}
  regularization: {weight: 1.0e-6}
