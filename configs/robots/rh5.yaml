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
rotor_inertia: {source: none}       # no rotor inertias / gear ratios are published for RH5:
                                    # armature 0 (as in the thesis)
# Joint limits of the thesis (set in its scripts), overriding the public URDF's limits, e.g. knee
# velocity 4.642 rad/s (URDF 2.247), knee position -0.026..1.43 rad (URDF 0..2.670), ankle roll
# +-0.995 rad (URDF +-0.524). position: [lower, upper] (rad), velocity (rad/s), torque (N m).
# Left and right are the same except the mirrored ranges of shoulder 2 and hip 2.
joint_limits:
  BodyPitch:    {position: [-0.367, 0.489],         velocity: 2.321,  torque: 140}
  BodyRoll:     {position: [-0.402, 0.402],         velocity: 2.321,  torque: 140}
  BodyYaw:      {position: [-0.523567, 0.523567],   velocity: 1.8326, torque: 23}
  ALShoulder1:  {position: [-3.0543, 3.0543],       velocity: 1.8326, torque: 135}
  ALShoulder2:  {position: [-0.5236, 1.571],        velocity: 1.8326, torque: 167}
  ALShoulder3:  {position: [-3.0543, 3.0543],       velocity: 1.8326, torque: 53}
  ARShoulder1:  {position: [-3.0543, 3.0543],       velocity: 1.8326, torque: 135}
  ARShoulder2:  {position: [-1.571, 0.5236],        velocity: 1.8326, torque: 167}
  ARShoulder3:  {position: [-3.0543, 3.0543],       velocity: 1.8326, torque: 53}
  LLHip1:       {position: [-0.7854, 0.7854],       velocity: 1.8326, torque: 135}
  LLHip2:       {position: [-0.4363, 0.8727],       velocity: 1.8326, torque: 135}
  LLHip3:       {position: [-1.16, 0.28],           velocity: 2.321,  torque: 378}
  LLKnee:       {position: [-0.026, 1.43],          velocity: 4.642,  torque: 325}
  LLAnkleRoll:  {position: [-0.99483767, 0.99483767], velocity: 6,    torque: 200}
  LLAnklePitch: {position: [-0.89884456, 0.78539816], velocity: 6,    torque: 200}
  LRHip1:       {position: [-0.7854, 0.7854],       velocity: 1.8326, torque: 135}
  LRHip2:       {position: [-0.8727, 0.4363],       velocity: 1.8326, torque: 135}
  LRHip3:       {position: [-1.16, 0.28],           velocity: 2.321,  torque: 378}
  LRKnee:       {position: [-0.026, 1.43],          velocity: 4.642,  torque: 325}
  LRAnkleRoll:  {position: [-0.99483767, 0.99483767], velocity: 6,    torque: 200}
  LRAnklePitch: {position: [-0.89884456, 0.78539816], velocity: 6,    torque: 200}
joint_groups:                       # named joint sets (regex): the experiments' group_overrides
  left leg: "LL.*"                  # and the columns of the walks' joint_kinematics figure
  right leg: "LR.*"
  torso: "Body.*"
reductions:
  fixed_arms: [BodyPitch, BodyRoll, BodyYaw, LLHip1, LLHip2, LLHip3, LLKnee, LLAnkleRoll,
               LLAnklePitch, LRHip1, LRHip2, LRHip3, LRKnee, LRAnkleRoll, LRAnklePitch]
  arms_free: [BodyPitch, BodyRoll, BodyYaw, ALShoulder1, ALShoulder2, ALShoulder3,
              ARShoulder1, ARShoulder2, ARShoulder3, LLHip1, LLHip2, LLHip3, LLKnee,
              LLAnkleRoll, LLAnklePitch, LRHip1, LRHip2, LRHip3, LRKnee, LRAnkleRoll,
              LRAnklePitch]
