# RH5 (DFKI), the robot of the thesis. Its URDF is not part of this repository: it is found in the
# folder named by the environment variable in `dir_env`, else in `default_dir` (relative to the
# project root) when that exists; otherwise every RH5 target is skipped with one message.
name: rh5
source: directory
dir_env: WBTO_RH5_DIR
default_dir: ../shared/robots/rh5
urdf: urdf/rh5.urdf
nominal:
  base_position: [0.0, 0.0, 0.87955]
  joints:                           # thesis nominal posture (rad); unnamed joints are 0
    BodyPitch: 0.2
    ALShoulder1: -0.25
    ALShoulder2: 0.1
    ARShoulder1: 0.25
    ARShoulder2: -0.1
    LLHip3: -0.33
    LLKnee: 0.63
    LLAnklePitch: -0.3
    LRHip3: -0.33
    LRKnee: 0.63
    LRAnklePitch: -0.3
  align_feet_to_ground: true
feet:
  left:  {frame: FL_SupportCenter}
  right: {frame: FR_SupportCenter}
sole: {length: 0.20, width: 0.08}   # thesis: 0.20 m x 0.08 m
friction_coefficient: 0.7           # choose
reductions:
  fixed_arms: [BodyPitch, BodyRoll, BodyYaw, LLHip1, LLHip2, LLHip3, LLKnee, LLAnkleRoll,
               LLAnklePitch, LRHip1, LRHip2, LRHip3, LRKnee, LRAnkleRoll, LRAnklePitch]
  arms_free: [BodyPitch, BodyRoll, BodyYaw, ALShoulder1, ALShoulder2, ALShoulder3,
              ARShoulder1, ARShoulder2, ARShoulder3, LLHip1, LLHip2, LLHip3, LLKnee,
              LLAnkleRoll, LLAnklePitch, LRHip1, LRHip2, LRHip3, LRKnee, LRAnkleRoll,
              LRAnklePitch]
