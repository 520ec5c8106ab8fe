# Talos (PAL Robotics) from the example-robot-data package: the embedded default robot.
name: talos
source: example-robot-data          # URDF/SRDF paths are relative to the package's robots/ folder
urdf: talos_data/robots/talos_reduced.urdf
srdf: talos_data/srdf/talos.srdf
nominal:
  srdf_configuration: half_sitting  # nominal posture read from the SRDF
  align_feet_to_ground: true        # shift the base so that the soles lie at z = 0
feet:                               # sole frames: z along the contact normal, x forward
  left:  {frame: left_sole_link}
  right: {frame: right_sole_link}
sole: {length: 0.20, width: 0.10}   # choose: rectangle of each sole (m), centred on the sole frame
friction_coefficient: 0.7           # choose
rotor_inertia: {source: srdf}       # <rotor_params> of the SRDF (rotor inertia 1e-5 kg m^2, gear
                                    # ratio 100 per joint): armature = inertia x ratio^2 = 0.1 kg m^2
joint_groups:                       # named joint sets (regex): the experiments' group_overrides
  left leg: "leg_left_.*"           # and the columns of the walks' joint_kinematics figure
  right leg: "leg_right_.*"
  torso: "torso_.*"
reductions:                         # joints kept free; all others are locked at the nominal posture
  fixed_arms: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint,
               leg_left_5_joint, leg_left_6_joint, leg_right_1_joint, leg_right_2_joint,
               leg_right_3_joint, leg_right_4_joint, leg_right_5_joint, leg_right_6_joint,
               torso_1_joint, torso_2_joint]
  arms_free: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint,
              leg_left_5_joint, leg_left_6_joint, leg_right_1_joint, leg_right_2_joint,
              leg_right_3_joint, leg_right_4_joint, leg_right_5_joint, leg_right_6_joint,
              torso_1_joint, torso_2_joint, arm_left_1_joint, arm_left_2_joint,
              arm_left_3_joint, arm_right_1_joint, arm_right_2_joint, arm_right_3_joint]
