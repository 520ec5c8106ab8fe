"""Whole-body QP stabilizer (controller kind ``wbc``): task-space feedback through the contacts.

Joint PD (``pd``) and the planner's Riccati gains (``feedback``) act on the joints only; the
floating base is moved by the contact forces, which they never choose. This controller does:
at every control step it solves one QP (ProxQP, dense) in the generalized accelerations and
the contact wrenches of the feet in contact, ``z = (a (nv,), w (6 nc,))``,

    min  sum_i  weight_i || A_i z - b_i ||^2
    s.t. M[:6] a + h[:6] = J_c[:, :6]' w              (unactuated base rows of the dynamics)
         J_c a + dJ_c v = -kd_contact J_c v           (feet in contact do not accelerate)
         per foot: fz >= min_normal_force, |fx|, |fy| <= mu' fz (pyramid inside Coulomb's
         cone), |tau_x| <= cop_margin W/2 fz, |tau_y| <= cop_margin L/2 fz (CoP inside the
         sole), |tau_z| <= mu' min(L, W)/2 fz
         -tau_max <= (M a + h - J_c' w)[6:] <= tau_max   (torque limits)

and applies ``tau = (M a + h - J_c' w)[6:]``. The tasks ``i`` (weights and gains in
``configs/controllers/wbc.yaml``), each a desired acceleration from a PD on the reference:

* ``com``: CoM acceleration ``a_ref + kp (c_ref - c) + kd (v_ref - v)`` (stance only);
  with ``anchor_to_feet`` the CoM reference is moved horizontally with the measured feet in
  contact (their mean offset from the planned feet), so a robot that landed off its plan
  balances over the feet it stands on instead of leaning towards the planned spot;
* ``base_orientation``: angular acceleration of the base (stance only; in flight the angular
  momentum is conserved and the base cannot be steered);
* ``posture``: joint accelerations ``a_ref + kp (q_ref - q) + kd (v_ref - v)``;
* ``swing_foot``: 6D acceleration of a foot not in contact (single support) towards its
  reference placement in the world;
* ``flight_foot``: in flight, each foot towards its reference position *relative to the CoM*
  (the CoM is ballistic and cannot be steered, but where the feet land relative to it can) and
  its reference orientation in the world (the feet land flat even when the base pitch is off);
* ``force``: wrenches towards the planned sole wrenches (regularisation);
* ``regularization``: ``|| a ||^2``.

References: ``q_ref, v_ref`` and ``a_ref`` (the derivative of the velocity spline) of
:class:`.interpolation.Reference`; the CoM and feet references are computed from them once at
construction. Contact schedule: a foot is in contact when the plan has it in contact at the
current knot *and* its measured sole is within ``touchdown_height`` of the floor (a late
touchdown stays a swing until the foot arrives). With ``qp_warm_start`` (the default) ProxQP
starts each step from the last solution of the same contact set (1.4 instead of 2.9 iterations
per step on a vertical jump). A QP that ProxQP does not solve falls back to
the torques of the previous step (counted in :meth:`gains_summary`, ``qp_failures``).

Backends (``backend`` in the config): ``native`` (the default) runs the step in the compiled
core (``wbto._native.WbcStep``, src/native/wbc.cpp: the same QP, statement by statement, with
ProxQP's dense C++ API); ``python`` runs :meth:`WholeBodyQPController._python_step`, the
readable reference below. The references of :meth:`_references` are computed here for both.
Without the compiled core, ``native`` raises :class:`wbto.native.NativeUnavailable` naming the
setting (no silent fallback). tests/test_native_wbc.py checks that the two agree.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbto import native
from wbto.native import BACKENDS
from wbto.solvers.qp_backend import proxqp

from .controllers import Controller
from .interpolation import contact_schedule, running_knot_at

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
LOCAL = pin.ReferenceFrame.LOCAL
SOLVED = proxqp.QPSolverOutput.PROXQP_SOLVED
TASKS = ("com", "base_orientation", "posture", "swing_foot", "flight_foot", "force",
         "regularization")


def _task(cfg: dict, name: str) -> tuple:
    """(weight, kp, kd) of task ``name`` in ``cfg['tasks']`` (missing gains: 0)."""
    spec = (cfg.get("tasks") or {}).get(name)
    if spec is None:
        raise ValueError(f"controller '{cfg.get('name')}': tasks.{name} is missing")
    weight = float(spec["weight"])
    kp = float(spec.get("kp", 0.0))
    kd = float(spec.get("kd", 2.0 * np.sqrt(kp)))
    return weight, kp, kd


def planned_wrenches(plan: dict, times: np.ndarray) -> np.ndarray:
    """(M, 2, 6) planned sole wrenches (sole frame) held over each running knot's interval."""
    k = running_knot_at(plan, times)
    return np.stack([np.asarray(plan["wrench_left"], float)[k],
                     np.asarray(plan["wrench_right"], float)[k]], axis=1)


class WholeBodyQPController(Controller):
    """The whole-body QP of the module docstring; ``controller(k, q, v)`` -> (nu,) torques."""

    kind = "wbc"
    default_damping = "explicit"

    def __init__(self, robot, cfg: dict, reference, plan: dict):
        super().__init__(robot, cfg, reference)
        if self.damping != "explicit":
            raise ValueError(f"controller '{self.name}': damping must be 'explicit' (the QP "
                             f"computes the whole torque), not '{self.damping}'")
        if reference.a is None:
            raise ValueError("wbc controller: the reference has no accelerations")
        missing = [key for key in ("in_contact_left", "in_contact_right", "wrench_left",
                                   "wrench_right") if key not in plan]
        if missing:
            raise ValueError(f"wbc controller: the plan lacks {missing}")
        self.model = robot.model
        self.data = self.model.createData()
        self.sides = ("left", "right")
        self.frames = [robot.feet[s].frame_id for s in self.sides]
        self.tasks = {name: _task(cfg, name) for name in TASKS}
        self.mu = float(cfg.get("friction_margin", 0.9)) * robot.friction_coefficient / np.sqrt(2)
        self.cop_margin = float(cfg.get("cop_margin", 0.9))
        self.fz_min = float(cfg.get("min_normal_force", 5.0))
        self.kd_contact = float(cfg.get("contact_damping", 10.0))
        self.touchdown_height = float(cfg.get("touchdown_height", 0.005))
        self.anchor = bool(cfg.get("anchor_to_feet", True))
        #: each step's QP starts from the last solution of the same contact set (ProxQP's
        #: WARM_START_WITH_PREVIOUS_RESULT) instead of the equality-constrained guess
        self.qp_warm_start = bool(cfg.get("qp_warm_start", True))
        self.sole = [(robot.feet[s].length, robot.feet[s].width) for s in self.sides]
        self.schedule = contact_schedule(plan, reference.t)
        self.w_ref = planned_wrenches(plan, reference.t)
        self._native = None
        self._references()
        self._qps = {}
        self._last_tau = np.array(reference.u[0], float)
        self.qp_failures = 0
        self.last = None
        self.steps = 0
        self.max_qp_iterations = 0
        self.backend = str(cfg.get("backend", "native"))
        if self.backend not in BACKENDS:
            raise ValueError(f"controller '{self.name}': backend '{self.backend}' not in "
                             f"{list(BACKENDS)}")
        self._native = self._native_step() if self.backend == "native" else None
        self._tau_out = np.zeros(robot.nu)

    # ------------------------------------------------------------------ the native step
    def _native_step(self):
        """The compiled twin of :meth:`_python_step` (``wbto._native.WbcStep``) with this
        controller's settings and references."""
        try:
            module = native.load()
        except native.NativeUnavailable as err:
            raise native.NativeUnavailable(
                f"controller '{self.name}' has backend: native (configs/controllers/"
                f"{self.name}.yaml), but {err}") from None
        tasks = dict(self.tasks)
        settings = {"tasks": tasks, "mu": self.mu, "cop_margin": self.cop_margin,
                    "fz_min": self.fz_min, "kd_contact": self.kd_contact,
                    "touchdown_height": self.touchdown_height, "anchor": self.anchor,
                    "qp_eps": float(self.cfg.get("qp_tolerance", 1e-8)),
                    "qp_max_iter": int(self.cfg.get("qp_max_iterations", 1000)),
                    "qp_warm_start": self.qp_warm_start}
        ref = self.reference
        feet = [{"translation": np.array([p.translation for p in self.foot_pose[j]]),
                 "rotation": np.array([p.rotation.reshape(9) for p in self.foot_pose[j]]),
                 "velocity": self.foot_vel[j], "acceleration": self.foot_acc[j]}
                for j in range(2)]
        reference = {"q": ref.q, "v": ref.v, "a": ref.a, "com": self.com_ref.reshape(len(ref), 9),
                     "schedule": self.schedule.astype(float),
                     "wrench": self.w_ref.reshape(len(ref), 12), "feet": feet}
        feet_geometry = [(int(fid), float(length), float(width))
                         for fid, (length, width) in zip(self.frames, self.sole)]
        return module.WbcStep(self.model.saveToString(), feet_geometry,
                              np.asarray(self.limits, float), settings, reference,
                              self._last_tau)

    # counters and the last solved step: the native step's own with backend native
    @property
    def steps(self) -> int:
        return self._native.steps if self._native is not None else self._steps

    @steps.setter
    def steps(self, value: int) -> None:
        self._steps = value

    @property
    def qp_failures(self) -> int:
        return self._native.qp_failures if self._native is not None else self._qp_failures

    @qp_failures.setter
    def qp_failures(self, value: int) -> None:
        self._qp_failures = value

    @property
    def max_qp_iterations(self) -> int:
        if self._native is not None:
            return self._native.max_qp_iterations
        return self._max_qp_iterations

    @max_qp_iterations.setter
    def max_qp_iterations(self, value: int) -> None:
        self._max_qp_iterations = value

    @property
    def last(self):
        """The last solved step: accelerations (nv,), sole wrenches {side: (6,)} (sole
        frame), torques (nu,); None before the first."""
        step = self._native
        if step is None:
            return self._last
        if not step.has_last:
            return None
        w = step.last_wrenches
        return {"a": step.last_a, "tau": step.tau,
                "wrenches": {self.sides[j]: w[6 * i:6 * i + 6]
                             for i, j in enumerate(step.last_contact)}}

    @last.setter
    def last(self, value) -> None:
        self._last = value

    # ------------------------------------------------------------------ references
    def _references(self) -> None:
        """CoM (M, 3) position / velocity / acceleration and per foot the (M,) SE3 placement,
        (M, 6) LOCAL_WORLD_ALIGNED velocity and classical acceleration of the reference."""
        ref, model, data = self.reference, self.model, self.model.createData()
        m = len(ref)
        self.com_ref = np.zeros((m, 3, 3))
        self.foot_pose = [[None] * m for _ in self.sides]
        self.foot_vel = np.zeros((2, m, 6))
        self.foot_acc = np.zeros((2, m, 6))
        for k in range(m):
            q, v, a = ref.q[k], ref.v[k], ref.a[k]
            pin.centerOfMass(model, data, q, v, a)  # also the kinematics with (q, v, a)
            self.com_ref[k] = data.com[0], data.vcom[0], data.acom[0]
            pin.updateFramePlacements(model, data)
            for j, fid in enumerate(self.frames):
                self.foot_pose[j][k] = data.oMf[fid].copy()
                self.foot_vel[j, k] = pin.getFrameVelocity(model, data, fid, LWA).vector
                self.foot_acc[j, k] = pin.getFrameClassicalAcceleration(model, data, fid,
                                                                        LWA).vector

    # ------------------------------------------------------------------ the QP
    def _qp(self, n: int, n_eq: int, n_in: int):
        key = (n, n_eq, n_in)
        if key not in self._qps:
            qp = proxqp.dense.QP(n, n_eq, n_in)
            qp.settings.eps_abs = float(self.cfg.get("qp_tolerance", 1e-8))
            qp.settings.eps_rel = 0.0
            qp.settings.max_iter = int(self.cfg.get("qp_max_iterations", 1000))
            qp.settings.verbose = False
            if self.qp_warm_start:
                qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._qps[key] = [qp, False]
        return self._qps[key]

    def _contact_rows(self, length: float, width: float) -> tuple:
        """((11, 6) C, (11,) upper bound) of one foot's rows ``C w <= upper``: friction
        pyramid, CoP inside the sole, yaw torque, normal force above ``min_normal_force``."""
        mu, s = self.mu, self.cop_margin
        rows = []
        for i, bound in ((0, mu), (1, mu), (3, s * width / 2), (4, s * length / 2),
                         (5, mu * min(length, width) / 2)):
            for sign in (1.0, -1.0):  # |w_i| <= bound fz
                r = np.zeros(6)
                r[i], r[2] = sign, -bound
                rows.append(r)
        r = np.zeros(6)
        r[2] = -1.0
        rows.append(r)
        upper = np.zeros(len(rows))
        upper[-1] = -self.fz_min
        return np.array(rows), upper

    def __call__(self, k, q, v):
        if self._native is not None:
            self._native.step_into(k, q, v, self._tau_out)
            return self._tau_out.copy()
        return self._python_step(k, q, v)

    def _python_step(self, k, q, v):
        """The reference implementation of the step (``backend: python``)."""
        model, data, ref = self.model, self.data, self.reference
        nv, nu = model.nv, self.robot.nu
        zero = np.zeros(nv)
        pin.computeJointJacobians(model, data, q)
        pin.centerOfMass(model, data, q, v, zero)  # kinematics with a = 0: the drift terms
        pin.updateFramePlacements(model, data)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, v)
        Jcom = pin.jacobianCenterOfMass(model, data, q, False)
        com, vcom, acom_drift = data.com[0].copy(), data.vcom[0].copy(), data.acom[0].copy()

        contact = []
        for j, fid in enumerate(self.frames):
            if self.schedule[k, j] and data.oMf[fid].translation[2] < self.touchdown_height:
                contact.append(j)
        nc = len(contact)
        n, n_eq, n_in = nv + 6 * nc, 6 + 6 * nc, nu + 11 * nc
        H = np.zeros((n, n))
        g = np.zeros(n)

        def add(A, b, weight, cols=slice(0, nv)):
            H[cols, cols] += weight * (A.T @ A)
            g[cols] -= weight * (A.T @ b)

        com_ref, vcom_ref, acom_ref = self.com_ref[k]
        offset = np.zeros(3)
        Jc, drift_c = [], []
        for j in contact:
            fid = self.frames[j]
            Jc.append(pin.getFrameJacobian(model, data, fid, LOCAL))
            drift_c.append(pin.getFrameClassicalAcceleration(model, data, fid, LOCAL).vector)
            offset[:2] += (data.oMf[fid].translation - self.foot_pose[j][k].translation)[:2] / nc
        stance = nc > 0
        w, kp, kd = self.tasks["com"]
        if stance and w > 0:
            target = com_ref + (offset if self.anchor else 0.0)
            a_des = acom_ref + kp * (target - com) + kd * (vcom_ref - vcom)
            add(Jcom, a_des - acom_drift, w)
        w, kp, kd = self.tasks["base_orientation"]
        if stance and w > 0:
            R, R_ref = data.oMi[1].rotation, pin.Quaternion(ref.q[k, 3:7] / np.linalg.norm(
                ref.q[k, 3:7])).toRotationMatrix()
            err = pin.log3(R_ref.T @ R)  # base frame
            a_des = ref.a[k, 3:6] - kp * err + kd * (ref.v[k, 3:6] - v[3:6])
            A = np.zeros((3, nv))
            A[:, 3:6] = np.eye(3)
            add(A, a_des, w)
        w, kp, kd = self.tasks["posture"]
        if w > 0:
            a_des = ref.a[k, 6:] + kp * (ref.q[k, 7:] - q[7:]) + kd * (ref.v[k, 6:] - v[6:])
            A = np.zeros((nu, nv))
            A[:, 6:] = np.eye(nu)
            add(A, a_des, w)
        w, kp, kd = self.tasks["swing_foot"] if nc else self.tasks["flight_foot"]
        if nc < 2 and w > 0:
            for j in (j for j in range(2) if j not in contact):
                fid = self.frames[j]
                J = pin.getFrameJacobian(model, data, fid, LWA)
                drift = pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector
                pose, target = data.oMf[fid], self.foot_pose[j][k]
                p_ref, v_ref = target.translation, self.foot_vel[j, k].copy()
                if not nc:  # flight: the foot's place relative to the CoM
                    p_ref = com + (p_ref - com_ref)
                    v_ref[:3] += vcom - vcom_ref
                err = np.concatenate([p_ref - pose.translation,
                                      pin.log3(target.rotation @ pose.rotation.T)])
                vel = pin.getFrameVelocity(model, data, fid, LWA).vector
                a_des = self.foot_acc[j, k] + kp * err + kd * (v_ref - vel)
                add(J, a_des - drift, w)
        w_reg = self.tasks["regularization"][0]
        H[:nv, :nv] += w_reg * np.eye(nv)
        w_force = self.tasks["force"][0]
        for i, j in enumerate(contact):
            cols = slice(nv + 6 * i, nv + 6 * i + 6)
            add(np.eye(6), self.w_ref[k, j], w_force, cols)

        A_eq = np.zeros((n_eq, n))
        b_eq = np.zeros(n_eq)
        A_eq[:6, :nv] = M[:6]
        b_eq[:6] = -h[:6]
        C = np.zeros((n_in, n))
        lo = np.full(n_in, -1e20)
        hi = np.zeros(n_in)
        # torque rows: (M a + h - J_c' w)[6:]
        C[:nu, :nv] = M[6:]
        tau_max = self.limits
        lo[:nu], hi[:nu] = -tau_max - h[6:], tau_max - h[6:]
        for i, (j, J, drift) in enumerate(zip(contact, Jc, drift_c)):
            cols = slice(nv + 6 * i, nv + 6 * i + 6)
            A_eq[:6, cols] = -J[:, :6].T
            rows = slice(6 + 6 * i, 12 + 6 * i)
            A_eq[rows, :nv] = J
            b_eq[rows] = -drift - self.kd_contact * (J @ v)
            C[:nu, cols] = -J[:, 6:].T
            r0 = nu + 11 * i
            C[r0:r0 + 11, cols], hi[r0:r0 + 11] = self._contact_rows(*self.sole[j])
        qp, ready = self._qp(n, n_eq, n_in)
        if ready:
            qp.update(H, g, A_eq, b_eq, C, lo, hi)
        else:
            qp.init(H, g, A_eq, b_eq, C, lo, hi)
            self._qps[(n, n_eq, n_in)][1] = True
        qp.solve()
        self.steps += 1
        self.max_qp_iterations = max(self.max_qp_iterations, int(qp.results.info.iter))
        if qp.results.info.status != SOLVED:
            self.qp_failures += 1
            return self._last_tau
        z = np.array(qp.results.x)
        tau = M[6:] @ z[:nv] + h[6:]
        for i, J in enumerate(Jc):
            tau -= J[:, 6:].T @ z[nv + 6 * i:nv + 6 * i + 6]
        self._last_tau = tau
        #: the last solved step: accelerations (nv,), sole wrenches {side: (6,)} (sole frame),
        #: torques (nu,)
        self.last = {"a": z[:nv], "tau": tau,
                     "wrenches": {self.sides[j]: z[nv + 6 * i:nv + 6 * i + 6]
                                  for i, j in enumerate(contact)}}
        return tau

    def gains_summary(self) -> dict:
        return {"kp": None, "kd": None, "damping": self.damping, "backend": self.backend,
                "tasks": {name: dict(zip(("weight", "kp", "kd"), vals))
                          for name, vals in self.tasks.items()},
                "qp_steps": self.steps, "qp_failures": self.qp_failures,
                "max_qp_iterations": self.max_qp_iterations}
