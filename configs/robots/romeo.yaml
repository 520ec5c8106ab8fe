# Romeo (Aldebaran / SoftBank Robotics), small model without hands, from the example-robot-data
# package (romeo_description). Its URDF gives two links principal moments that no rigid body has
# (RShoulderYawLink, RElbowYawLink: A + B < C, izz of the right arm 10x below the left arm's):
# MuJoCo refuses the model. `model_fixes` mends them for Pinocchio and MuJoCo alike, so the URDF
# is used as it is (`wbto robot check romeo` prints what was mended). Not in the default build:
# `snakemake --config robots='[romeo]'`.
name: romeo
source: example-robot-data          # URDF/SRDF paths relative to the package's robots/ folder
urdf: romeo_description/urdf/romeo_small.urdf
srdf: romeo_description/srdf/romeo_small.srdf
nominal: {srdf_configuration: half_sitting, align_feet_to_ground: true}
feet:                               # sole frames added at load time: z the contact normal
  left:  {frame: left_sole_centre,  link: l_ankle, translation: [0.022, 0.0, -0.0684],
          rpy: [0.0, 0.0, 0.0]}
  right: {frame: right_sole_centre, link: r_ankle, translation: [0.022, 0.0, -0.0684],
          rpy: [0.0, 0.0, 0.0]}
sole: {length: 0.18, width: 0.10}   # choose (m)
friction_coefficient: 0.7           # choose
rotor_inertia:                      # the URDF gives no rotor data: armature 0.01 kg m^2 (choose)
  source: config
  armature: [{joints: {glob: ["*"]}, value: 0.01}]
model_fixes:
  inertia: balance                  # raise the smallest principal moment to C - B where A + B < C
reductions:                         # joints kept free; all others locked at the nominal posture
  fixed_arms: {regex: ["[LR](Hip(Yaw|Roll|Pitch)|KneePitch|Ankle(Pitch|Roll))", "TrunkYaw"]}
  arms_free: {regex: ["[LR](Hip(Yaw|Roll|Pitch)|KneePitch|Ankle(Pitch|Roll))", "TrunkYaw",
                      "[LR](Shoulder(Pitch|Yaw)|Elbow(Roll|Yaw))"]}
joint_groups:                       # named joint sets (regex): the experiments' group_overrides
  left leg: "L(Hip(Yaw|Roll|Pitch)|KneePitch|Ankle(Pitch|Roll))"
  right leg: "R(Hip(Yaw|Roll|Pitch)|KneePitch|Ankle(Pitch|Roll))"
  torso: "TrunkYaw"
