# Stabilizer with the solver's Riccati gains:
#   tau = feedforward_scale * u_ff + gain_scale * K (x ⊖ x_ref), clipped to the URDF limits,
# x ⊖ x_ref = (pin.difference(model, q_ref, q), v - v_ref)  (sign convention of K in
# docs/data-format.md; K interpolated like the torques, see `controls` in simulation.yaml).
# damping: implicit = the non-positive diagonal joint-velocity gains d_i = K[i, nv+6+i] (a joint's
#   own damping) go into the actuator bias at every step (force = ctrl + d_i qdot_i, integrated
#   implicitly by implicitfast), the rest of K (x ⊖ x_ref) stays in ctrl (explicit); same law,
#   clipped to the torque limit by the actuator forcerange. explicit = the whole torque computed
#   outside MuJoCo from the state at the start of each step. The plans' diagonal damping gains
#   reach 280 (Talos) and 560 N m s/rad (RH5), far above the PD's kd; measured on the forward
#   jumps, explicit is stable in flight (<= 0.4 % sign flips per joint) but RH5's BodyRoll
#   torque flips at 3 % of the steps of the hold, implicit at <= 0.5 %.
name: feedback
kind: feedback
damping: implicit
gain_scale: 1.0
feedforward_scale: 1.0
clip_to_torque_limits: true
