# Unitree G1 (29 dof, no hands) from the example-robot-data package, configured without any
# code: its URDF has no sole frame and there is no SRDF, so the soles are defined here by a link
# and an offset, the nominal posture is solved (flat feet on the ground) and the reductions are
# joint-name patterns. Not in the default build: `snakemake --config robots='[g1]'`.
name: g1
source: example-robot-data          # URDF path relative to the package's robots/ folder
urdf: g1_description/urdf/g1_29dof_rev_1_0.urdf
nominal:
  base_position: [0.0, 0.0, 0.75]   # pelvis (m); x, y kept, the height set by standing
  joints:                           # initial guess of the legs (rad), angles of the others
    left_hip_pitch_joint: -0.2
    left_knee_joint: 0.4
    left_ankle_pitch_joint: -0.2
    right_hip_pitch_joint: -0.2
    right_knee_joint: 0.4
    right_ankle_pitch_joint: -0.2
    left_shoulder_roll_joint: 0.2   # arms slightly away from the body
    right_shoulder_roll_joint: -0.2
    left_elbow_joint: 0.6
    right_elbow_joint: 0.6
  standing:                         # solve the legs for flat soles at z = 0 (wbto.robots.posture)
    joints: {regex: ["(left|right)_(hip_(pitch|roll|yaw)|knee|ankle_(pitch|roll))_joint"]}
    base_height: 0.75               # choose: pelvis height (m); legs straight at about 0.79 m
    tolerance: 1.0e-10              # largest sole residual accepted (m, rad)
    max_iterations: 50
feet:                               # sole frames added at load time: z the contact normal, x forward
  left:                             # ankle_roll_link: its 4 collision spheres (r 5 mm) touch the
    frame: left_sole                # ground at z = -0.035 m, x -0.05..0.12 m, y +-0.025..0.03 m
    link: left_ankle_roll_link
    translation: [0.035, 0.0, -0.035]   # (m) centre of the contact points, on their bottom plane
    rpy: [0.0, 0.0, 0.0]            # the link's axes are already z up, x forward
  right:
    frame: right_sole
    link: right_ankle_roll_link
    translation: [0.035, 0.0, -0.035]
    rpy: [0.0, 0.0, 0.0]
sole: {from: collision}             # the rectangle of the contact spheres' centres: 0.17 x 0.06 m
                                    # (`wbto robot check` prints it; or give length, width in m)
friction_coefficient: 0.7           # choose
rotor_inertia:                      # the URDF gives no rotor data (and there is no SRDF):
  source: config                    # choose: armature (reflected rotor inertia, kg m^2) 0.01 on
  armature:                         # every joint, the default of MuJoCo Menagerie's G1 model
    - {joints: {glob: ["*"]}, value: 0.01}  # (unitree_g1/g1.xml); with 0 the feedback
                                            # controller's velocity gains are unstable at 1 ms
# The URDF's limits are used as they are (add `joint_limits` to override some, as rh5.yaml does).
reductions:                         # joints kept free; all others locked at the nominal posture
  fixed_arms:                       # legs and waist: 15 joints
    regex: ["(left|right)_(hip_(pitch|roll|yaw)|knee|ankle_(pitch|roll))_joint",
            "waist_(yaw|roll|pitch)_joint"]
  arms_free:                        # and shoulders and elbows (wrists locked): 23 joints
    glob: ["*_hip_*_joint", "*_knee_joint", "*_ankle_*_joint", "waist_*_joint",
           "*_shoulder_*_joint", "*_elbow_joint"]
joint_groups:                       # named joint sets (regex): the experiments' group_overrides
                                    # and the columns of the walks' joint_kinematics figure
  left leg: "left_(hip_(pitch|roll|yaw)|knee|ankle_(pitch|roll))_joint"
  right leg: "right_(hip_(pitch|roll|yaw)|knee|ankle_(pitch|roll))_joint"
  torso: "waist_(yaw|roll|pitch)_joint"
