# The thesis controller: joint-space PD + planned feed-forward torques,
#   tau = feedforward_scale * u_ff + Kp (q_ref - q) + Kd (v_ref - v), clipped to the URDF limits.
# Gains per joint: gains.default, overridden by gains.robots.<robot>.default, overridden by the
# first regular expression of gains.robots.<robot>.joints matching the joint name (re.fullmatch).
# kp in N m / rad, kd in N m s / rad. Values: choose (tuned by hand on standing).
# damping: implicit = MuJoCo evaluates the PD in the joint actuators (biasprm = 0, -kp, -kd;
#   ctrl = u_ff + kp q_ref + kd v_ref; the actuator forcerange clips the total torque), so the
#   implicitfast integrator treats -kd qdot implicitly: stable for any kd. explicit = the torque
#   is computed outside MuJoCo from the state at the start of each 1 ms step (the former scheme):
#   unstable where kd dt / I_eff > 2, e.g. RH5's ankle roll in flight (kd 8, I_eff ~ 2.8e-3 kg m^2:
#   2.9), whose torque then flips between +-limit at almost every step.
name: pd
kind: pd
damping: implicit
feedforward_scale: 1.0
clip_to_torque_limits: true
gains:
  default: {kp: 200.0, kd: 5.0}
  robots:
    talos:
      joints:
        "leg_.*": {kp: 600.0, kd: 12.0}
        "torso_.*": {kp: 600.0, kd: 12.0}
        "arm_.*": {kp: 150.0, kd: 3.0}
    rh5:
      joints:
        "L[LR](Hip|Knee|Ankle).*": {kp: 400.0, kd: 8.0}
        "Body.*": {kp: 400.0, kd: 8.0}
        "A[LR]Shoulder.*": {kp: 100.0, kd: 2.0}
