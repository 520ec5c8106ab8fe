# MuJoCo validation settings (wbto.simulation.run.simulate_plan).
dt: 0.001                 # s, MuJoCo timestep = control period (1 kHz)
# Integrator: implicitfast (semi-implicit Euler with implicit velocity-dependent forces, the
# integrator MuJoCo recommends for stability). The joint PD is evaluated by MuJoCo's actuators
# (one `general` actuator per joint: force = ctrl - kp q - kd qdot, ctrl = u_ff + kp q_ref +
# kd v_ref, clipped to the torque limit), so implicitfast integrates the damping -kd qdot
# implicitly: a PD computed outside MuJoCo (explicit damping) is unstable when
# kd dt / I_eff > 2, e.g. RH5's ankle roll in flight (2.9; its torque flipped sign at 98 % of the
# 1 ms steps). See `damping` in configs/controllers/*.yaml. implicitfast needs one model
# evaluation per step (RK4: four) and stays stable with the stiff sole contacts below.
integrator: implicitfast
hold_s: 3.0               # s, after the plan the last reference is held (q, zero v, last u);
                          # `upright` is decided at the end of the hold (long enough to reveal
                          # a slow fall: with 0.5 s most falls happened after the end)
controls: pchip           # planned torques and gains between knots: pchip | cubic | linear | zoh
                          # (states are always cubic splines, piecewise between impulses).
                          # pchip, the shape-preserving cubic: where the torques jump between
                          # 1 ms knots (the take-off of the executable jumps) the cubic spline
                          # overshot and the Riccati feedback lost RH5's jumps at 0.49 s
                          # (docs/validation.md); pchip does not overshoot
meshes: true              # load visual meshes (only inertias matter for dynamics)
joint_limits: true        # enforce URDF joint position limits in MuJoCo
rollout: true             # a controller whose ctrl does not depend on the measured state (pd
                          # with implicit damping) runs in mujoco.rollout, MuJoCo's own C loop;
                          # false: the Python step loop (the reference; identical arrays)
progress_interval: 0.25   # s of simulated time between progress lines on stderr
contact:                  # sole boxes vs ground plane (the only collisions)
  condim: 3               # point contacts with tangential friction (mu from the robot config)
  cone: elliptic
  impratio: 1.0
  torsional_friction: 0.005
  rolling_friction: 0.0001
  solref: [0.005, 1.0]    # (time constant s, damping ratio): stiffer than MuJoCo's 0.02 (>= 2 dt)
  solimp: [0.9, 0.95, 0.001, 0.5, 2.0]
  sole_thickness: 0.01    # m, box thickness; its bottom face lies on the sole plane
fall:                     # the robot has fallen at the first step where either holds; upright =
                          # never fallen during plan + hold (fallen_at_s = that step's time)
  min_base_height_fraction: 0.7   # base height below this fraction of the nominal base height
  max_tilt_deg: 30.0              # angle between the base z axis and the world vertical
push: null                # optional push on the base body, e.g. {weight_fraction: 0.1,
                          # duration_s: 0.1, direction: [0, 1, 0], at: hold | double_support,
                          # delay_s: 0.5}: weight_fraction x the robot's weight along direction
                          # (world), `delay_s` after the end of the plan (hold) or after the
                          # first touchdown that ends a single support (the walks)
