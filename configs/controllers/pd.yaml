# The thesis controller: joint-space PD + planned feed-forward torques,
#   tau = u_ff + Kp (q_ref - q) + Kd (v_ref - v), clipped to the URDF torque limits.
# kp (N m / rad) and kd (N m s / rad): a number (all joints), a list (one per actuated joint) or a
# mapping regular expression -> value, matched with re.fullmatch on the joint name, first match
# wins (keys cover the joint names of both robots; the last key ".*" is the fallback).
# Values: choose (tuned by hand on standing and on the vertical jump).
name: pd
kind: pd
feedforward: true
clip_to_torque_limits: true
kp:
  "leg_.*": 600.0                     # talos legs
  "torso_.*": 600.0                   # talos torso
  "arm_.*": 150.0                     # talos arms
  "L[LR](Hip|Knee|Ankle).*": 400.0    # rh5 legs
  "Body.*": 400.0                     # rh5 torso
  "A[LR]Shoulder.*": 100.0            # rh5 arms
  ".*": 200.0
kd:
  "leg_.*": 12.0
  "torso_.*": 12.0
  "arm_.*": 3.0
  "L[LR](Hip|Knee|Ankle).*": 8.0
  "Body.*": 8.0
  "A[LR]Shoulder.*": 2.0
  ".*": 5.0
