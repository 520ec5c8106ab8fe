# Stabilizer with the solver's Riccati gains:
#   tau = feedforward_scale * u_ff + gain_scale * K (x ⊖ x_ref), clipped to the URDF limits,
# x ⊖ x_ref = (pin.difference(model, q_ref, q), v - v_ref)  (sign convention of K in
# docs/data-format.md; K interpolated like the torques, see `controls` in simulation.yaml).
name: feedback
kind: feedback
gain_scale: 1.0
feedforward_scale: 1.0
clip_to_torque_limits: true
