# Stabilizer with the solver's Riccati gains: tau = u_ff + feedback_scale * K (x ⊖ x_ref),
# x ⊖ x_ref = (pin.difference(model, q_ref, q), v - v_ref)  (sign convention of K in
# docs/data-format.md), clipped to the URDF torque limits.
name: feedback
kind: feedback
use_feedback_gains: true
feedback_scale: 1.0
feedforward: true
clip_to_torque_limits: true
