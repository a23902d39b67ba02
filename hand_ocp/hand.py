"""``Hand``: the model users meet. It holds one URDF model and its cached Functions."""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np

from hand_ocp import (
    anthropometry,
    muscle_file,
    musculotendon_dynamics,
    musculotendon_paths,
    skeletal_dynamics,
    symbolic,
    urdf,
)
from hand_ocp.symbolic import bridge, codegen

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
"""Gravity in {BH}, m/s²: along -z of {BH}, i.e. the hand palm-down on a table with the
fingers horizontal (thesis Fig 2.8 posture)."""

_SIDES = ("right", "left")


def _check_side(side):
    if side not in _SIDES:
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    return side


class Hand:
    """A hand (or upper-limb) model: a URDF loaded into Pinocchio plus its CasADi Functions.

    Build one with :meth:`default`, :meth:`from_hand_length`, :meth:`upper_limb` or
    :meth:`from_urdf`. Every numeric method ``foo(...)`` has a twin ``foo_fun()`` returning
    the cached, named ``casadi.Function`` it evaluates. Numeric methods accept one state
    (shape ``(nq,)``) or a trajectory (shape ``(T, nq)``) and return the same leading shape.

    Attributes
    ----------
    nq : int
        Number of DoFs.
    joint_names : list of str
        In the order of ``q`` (thesis order: thumb, index, middle, ring, little).
    urdf_path : pathlib.Path
    pinocchio_model : pinocchio.Model
        Numeric model, with ``gravity`` set to :attr:`gravity_vector`.
    dofs : list of urdf.Joint or None
        Joint table (labels, ranges, sources) for generated models.
    """

    def __init__(self, urdf_text, *, urdf_path=None, dofs=None, gravity=DEFAULT_GRAVITY, side="right", description="", muscles=None, reference_lengths=None):
        import pinocchio as pin

        self.side = _check_side(side)
        self.description = description
        self.urdf_text = urdf_text
        try:
            self.pinocchio_model = pin.buildModelFromXML(urdf_text)
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError from C++
            raise ValueError(f"cannot build a Pinocchio model from this URDF: {exc}") from exc
        model = self.pinocchio_model
        if model.nq != model.nv or any(model.joints[i].nq != 1 for i in range(1, model.njoints)):
            raise ValueError("hand_ocp models need single-DoF (revolute/prismatic) joints only")
        if model.nq == 0:
            raise ValueError("the URDF has no movable joint")
        gravity = np.asarray(gravity, dtype=float).reshape(-1)
        if gravity.shape != (3,) or not np.all(np.isfinite(gravity)):
            raise ValueError(f"gravity must be 3 finite numbers (m/s²), got {gravity}")
        self.gravity_vector = gravity
        model.gravity.linear = gravity
        self.nq = model.nq
        self.joint_names = [model.names[i] for i in range(1, model.njoints)]
        if dofs is not None and [d.name for d in dofs] != self.joint_names:
            raise ValueError("the DoF table does not match the joint order Pinocchio read from the URDF")
        self.dofs = dofs
        if urdf_path is None:
            digest = hashlib.sha256(urdf_text.encode()).hexdigest()[:16]
            urdf_path = bridge.cache_root() / "urdf" / f"{model.name or 'model'}-{digest}.urdf"
            if not urdf_path.exists():
                urdf.write_urdf(urdf_text, urdf_path)
        self.urdf_path = Path(urdf_path)
        self.passive_parameters = skeletal_dynamics.PassiveParameters.thesis(self.joint_names)
        self._functions = {}
        self._compiled = {}
        self._pin_functions = None
        self.body_names = None
        self.muscle_file = None if muscles is None else Path(muscles)
        self.muscle_paths = []
        if muscles is not None:
            links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
            self.muscle_paths = muscle_file.load(muscles, links, reference_lengths, side=self.side, on_chain=self._on_chain)

    def _on_chain(self, link, a, b):
        """Whether ``link`` is ``a``, ``b`` or a link moved by a joint between them."""
        model = self.pinocchio_model
        if link in (a, b):
            return True
        joint = lambda name: model.frames[model.getFrameId(name)].parentJoint  # noqa: E731
        between = set(model.supports[joint(a)]) ^ set(model.supports[joint(b)])
        return joint(link) in between

    # -- construction ------------------------------------------------------------------
    @classmethod
    def from_geometry(cls, geometry, upper_limb=False, gravity=DEFAULT_GRAVITY, description=""):
        """A hand (or upper limb) from an explicit :class:`hand_ocp.urdf.HandGeometry`.

        Use it to set subject-specific values: ``BH_T_BT`` of Eq 2.5 (``bt_angles``,
        ``bt_origin``), D-H offsets ``d_k`` (``dh_offsets``), ray bases or bones.
        """
        description = description or f"{'33-DoF upper limb' if upper_limb else '26-DoF hand'}, {geometry.side}, custom geometry"
        from hand_ocp import muscle_design

        tree, text = urdf.build(geometry, upper_limb)
        muscles = muscle_design.DEFAULT_FILE if muscle_design.DEFAULT_FILE.exists() else None
        hand = cls(
            text,
            dofs=tree.dofs,
            gravity=gravity,
            side=geometry.side,
            description=description,
            muscles=muscles,
            reference_lengths=muscle_design.reference_lengths(geometry),
        )
        hand.geometry = geometry
        return hand

    @classmethod
    def default(cls, side="right", gravity=DEFAULT_GRAVITY):
        """The thesis hand: 26 DoF, Table 2.5 anthropometry (hand length 180 mm)."""
        geometry = replace(urdf.HandGeometry.default(), side=_check_side(side))
        return cls.from_geometry(geometry, gravity=gravity, description=f"26-DoF {side} hand, thesis Table 2.5")

    @classmethod
    def from_hand_length(cls, hand_length, side="right", hand_breadth=None, gravity=DEFAULT_GRAVITY):
        """A 26-DoF hand scaled to ``hand_length`` (m): Buchholz et al. (1992) + Eq 2.30.

        Parameters
        ----------
        hand_length : float
            Distal wrist crease to the tip of the middle finger, m.
        hand_breadth : float, optional
            Across MCP2-MCP5, m; default 0.45 x hand length.
        """
        hand_length = anthropometry.check_hand_length(hand_length)
        segments = anthropometry.scaled_segments(hand_length)
        geometry = replace(urdf.HandGeometry.default(segments, hand_length, hand_breadth), side=_check_side(side))
        return cls.from_geometry(geometry, gravity=gravity, description=f"26-DoF {side} hand, HL = {hand_length * 1e3:.1f} mm")

    @classmethod
    def upper_limb(cls, side="right", hand_length=None, gravity=DEFAULT_GRAVITY):
        """The 33-DoF variant: shoulder 3, elbow 2 (incl. pronation), wrist 2, hand 26.

        The world frame is thorax-fixed (x anterior, y left, z up); gravity defaults to
        -z of that frame.
        """
        if hand_length is None:
            geometry = urdf.HandGeometry.default()
        else:
            hl = anthropometry.check_hand_length(hand_length)
            geometry = urdf.HandGeometry.default(anthropometry.scaled_segments(hl), hl)
        geometry = replace(geometry, side=_check_side(side))
        return cls.from_geometry(geometry, upper_limb=True, gravity=gravity, description=f"33-DoF {side} upper limb")

    @classmethod
    def from_urdf(cls, path, gravity=DEFAULT_GRAVITY, side="right", muscles=None):
        """Any URDF with revolute joints (and optionally a muscle file).

        Passive torques apply to joints named as hand_ocp's; ``scaled`` muscle-file coordinates
        need the file's ``[reference_lengths]`` table.
        """
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise ValueError(f"cannot read URDF {path}: {exc.strerror}") from exc
        urdf.validate_urdf(text)
        return cls(text, urdf_path=path, gravity=gravity, side=side, description=f"URDF {path.name}", muscles=muscles)

    @classmethod
    def from_files(cls, urdf_path, muscles, gravity=DEFAULT_GRAVITY, side="right"):
        """A user model: a URDF and a muscle file (format of :mod:`hand_ocp.muscle_file`)."""
        return cls.from_urdf(urdf_path, gravity=gravity, side=side, muscles=muscles)

    def __repr__(self):
        return f"Hand({self.description or self.urdf_path.name}, nq={self.nq}, backend={symbolic.backend_name()!r})"

    # -- validation --------------------------------------------------------------------
    def _vector(self, x, name):
        arr = np.asarray(x, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.nq:
            raise ValueError(
                f"{name} must have shape ({self.nq},) or (T, {self.nq}) -- one value per joint in "
                f"Hand.joint_names order -- got shape {arr.shape}"
            )
        bad = ~np.isfinite(arr)
        if bad.any():
            cols = sorted(set(np.nonzero(bad)[-1].tolist()))
            names = ", ".join(self.joint_names[c] for c in cols[:5])
            raise ValueError(f"{name} has non-finite values (NaN or inf) for joint(s) {names}")
        return arr

    def out_of_range(self, q, tolerance=1e-9):
        """Names of joints whose angle lies outside the range of motion in any row of ``q``."""
        q = np.atleast_2d(self._vector(q, "q"))
        lo, hi = self.pinocchio_model.lowerPositionLimit, self.pinocchio_model.upperPositionLimit
        bad = ((q < lo - tolerance) | (q > hi + tolerance)).any(axis=0)
        return [n for n, b in zip(self.joint_names, bad) if b]

    def _evaluate(self, fun, *arrays, names=("q", "v", "a")):
        arrays = [self._vector(x, n) for x, n in zip(arrays, names)]
        batch = arrays[0].ndim == 2
        if any((x.ndim == 2) != batch or (batch and x.shape[0] != arrays[0].shape[0]) for x in arrays):
            raise ValueError("all inputs must be single states (nq,) or trajectories with the same number of rows (T, nq)")
        if not batch:
            res = fun(*arrays)
            return np.asarray(res.full()).ravel() if fun.n_out() == 1 else [np.asarray(r.full()) for r in res]
        mapped = fun.map(arrays[0].shape[0], "serial")
        res = mapped(*[x.T for x in arrays])
        return np.asarray(res.full()).T if fun.n_out() == 1 else [np.asarray(r.full()) for r in res]

    # -- symbolic Functions ------------------------------------------------------------
    def _pinocchio(self):
        if self._pin_functions is None:
            self._pin_functions, self.body_names = symbolic.load_functions(self.urdf_text, self.pinocchio_model, self.gravity_vector)
        return self._pin_functions

    def _cached(self, name, build, compiled=False):
        if name not in self._functions:
            self._functions[name] = build()
        if not compiled:
            return self._functions[name]
        if name not in self._compiled:
            self._compiled[name] = codegen.compiled(self._functions[name])
        return self._compiled[name]

    def _symbols(self):
        return ca.SX.sym("q", self.nq), ca.SX.sym("v", self.nq), ca.SX.sym("a", self.nq)

    def inverse_dynamics_fun(self, compiled=False):
        """``inverse_dynamics(q, v, a) -> tau``: link torque ``M q'' + c + g`` (Eq 2.29b), N·m.

        Pinocchio's RNEA on ``casadi.SX``. ``compiled=True`` returns the same graph as
        generated, compiled C.
        """

        def build():
            q, v, a = self._symbols()
            tau = self._pinocchio()["rnea"](q, v, a)
            return ca.Function("inverse_dynamics", [q, v, a], [tau], ["q", "v", "a"], ["tau"])

        return self._cached("inverse_dynamics", build, compiled)

    def inverse_dynamics(self, q, v, a):
        """Link torque ``tau_Link = M(q) q'' + c(q, q') + g(q)`` (Eq 2.29b).

        Parameters
        ----------
        q : array_like, shape (nq,) or (T, nq)
            Joint angles, rad.
        v, a : array_like, same shape
            Joint velocities, rad/s, and accelerations, rad/s².

        Returns
        -------
        numpy.ndarray, same shape
            N·m.
        """
        return self._evaluate(self.inverse_dynamics_fun(), q, v, a)

    def mass_matrix_fun(self, compiled=False):
        """``mass_matrix(q) -> M`` (nq, nq), kg·m²: Pinocchio's CRBA on ``casadi.SX``."""

        def build():
            q = ca.SX.sym("q", self.nq)
            return ca.Function("mass_matrix", [q], [self._pinocchio()["mass_matrix"](q)], ["q"], ["M"])

        return self._cached("mass_matrix", build, compiled)

    def mass_matrix(self, q):
        """Joint-space inertia matrix ``M(q)``, kg·m², shape (nq, nq) (single state only)."""
        q = self._vector(q, "q")
        if q.ndim != 1:
            raise ValueError("mass_matrix takes one state q of shape (nq,)")
        return np.asarray(self.mass_matrix_fun()(q).full())

    def gravity_fun(self, compiled=False):
        """``gravity(q) -> g``: generalised gravity ``g(q)`` (Eq 2.29b), N·m."""

        def build():
            q = ca.SX.sym("q", self.nq)
            return ca.Function("gravity", [q], [self._pinocchio()["gravity"](q)], ["q"], ["g"])

        return self._cached("gravity", build, compiled)

    def gravity(self, q):
        """Generalised gravity torque ``g(q)``, N·m."""
        return self._evaluate(self.gravity_fun(), q)

    def body_placements_fun(self):
        """``body_placements(q) -> (p, R)``: p (3, n_bodies) m, R (3, 3 n_bodies); see :attr:`body_names`."""

        def build():
            q = ca.SX.sym("q", self.nq)
            p, R = self._pinocchio()["body_placements"](q)
            return ca.Function("body_placements", [q], [p, R], ["q"], ["p", "R"])

        return self._cached("body_placements", build)

    def body_placements(self, q):
        """World (base-frame) placement of every link at one posture.

        Returns
        -------
        dict of str -> numpy.ndarray, shape (4, 4)
            Homogeneous transforms, metres, keyed by link name.
        """
        q = self._vector(q, "q")
        if q.ndim != 1:
            raise ValueError("body_placements takes one state q of shape (nq,)")
        p, R = self.body_placements_fun()(q)
        p, R = np.asarray(p.full()), np.asarray(R.full())
        out = {}
        for k, name in enumerate(self.body_names):
            T = np.eye(4)
            T[:3, :3] = R[:, 3 * k : 3 * k + 3]
            T[:3, 3] = p[:, k]
            out[name] = T
        return out

    def damping_torque_fun(self):
        """``damping_torque(v) -> tau_d``: the thesis' ``K q'`` (Eq 2.31, Table 2.6), N·m."""

        def build():
            v = ca.SX.sym("v", self.nq)
            tau = skeletal_dynamics.damping_torque_expr(v, self.passive_parameters)
            return ca.Function("damping_torque", [v], [tau], ["v"], ["tau_d"])

        return self._cached("damping_torque", build)

    def damping_torque(self, v):
        """Thesis damping torque ``tau_d = K q'`` (Eq 2.31), N·m: the torque that overcomes damping."""
        return self._evaluate(self.damping_torque_fun(), v, names=("v",))

    def stiffness_torque_fun(self):
        """``stiffness_torque(q) -> tau_s``: Eqs 2.32-2.33 (Table 2.8), the torque the tissues apply, N·m."""

        def build():
            q = ca.SX.sym("q", self.nq)
            tau = skeletal_dynamics.stiffness_torque_expr(q, self.passive_parameters)
            return ca.Function("stiffness_torque", [q], [tau], ["q"], ["tau_s"])

        return self._cached("stiffness_torque", build)

    def stiffness_torque(self, q):
        """Stiffness torque ``tau_s(q)`` the tissues apply (Eqs 2.32-2.33), N·m."""
        return self._evaluate(self.stiffness_torque_fun(), q)

    def passive_torque_fun(self):
        """``passive_torque(q, v) -> tau_p``: ``-K v + tau_s(q)``, the torque the tissues apply, N·m."""

        def build():
            q, v, _ = self._symbols()
            tau = skeletal_dynamics.passive_torque_expr(q, v, self.passive_parameters)
            return ca.Function("passive_torque", [q, v], [tau], ["q", "v"], ["tau_p"])

        return self._cached("passive_torque", build)

    def passive_torque(self, q, v):
        """Torque the passive tissues apply to each joint, ``-K q' + tau_s(q)``, N·m."""
        return self._evaluate(self.passive_torque_fun(), q, v)

    def joint_torque_fun(self, convention="physical", compiled=False):
        """``joint_torque(q, v, a) -> tau``: torque the muscles must supply (Eq 2.29), N·m.

        ``convention="physical"`` (default): ``tau_Link + K v - tau_s(q)``;
        ``convention="thesis"``: Eq 2.29b as printed, ``tau_Link + K v + tau_s(q)``.
        """

        def build():
            q, v, a = self._symbols()
            tau_link = self._pinocchio()["rnea"](q, v, a)
            tau = skeletal_dynamics.joint_torque_expr(tau_link, q, v, self.passive_parameters, convention)
            return ca.Function(f"joint_torque_{convention}", [q, v, a], [tau], ["q", "v", "a"], ["tau"])

        if convention not in ("physical", "thesis"):
            raise ValueError(f"convention must be 'physical' or 'thesis', got {convention!r}")
        return self._cached(f"joint_torque_{convention}", build, compiled)

    def joint_torque(self, q, v, a, convention="physical"):
        """Torque the muscles must supply, ``tau_Link - passive_torque`` (Eq 2.29), N·m.

        Parameters
        ----------
        q, v, a : array_like, shape (nq,) or (T, nq)
            rad, rad/s, rad/s².
        convention : {"physical", "thesis"}
            See :mod:`hand_ocp.skeletal_dynamics`.
        """
        return self._evaluate(self.joint_torque_fun(convention), q, v, a)

    # -- skeletal kinematics (model 1) -------------------------------------------------
    @property
    def marker_set(self):
        """The Fig 2.7 markers on this hand (:func:`hand_ocp.skeletal_kinematics.default_marker_set`)."""
        if getattr(self, "_marker_set", None) is None:
            from hand_ocp import skeletal_kinematics

            if not hasattr(self, "geometry"):
                raise ValueError("the default marker set needs a generated hand (Hand.default, from_hand_length, upper_limb)")
            self._marker_set = skeletal_kinematics.default_marker_set(self)
        return self._marker_set

    def marker_positions_fun(self, markers=None):
        """``marker_positions(q) -> X`` (3, n_markers): markers in the base frame, m."""
        markers = self.marker_set if markers is None else list(markers)
        key = "marker_positions:" + ",".join(f"{m.name}@{m.body}:{m.position.tolist()}" for m in markers)

        def build():
            q = ca.SX.sym("q", self.nq)
            p, R = self._pinocchio()["body_placements"](q)
            col = {name: k for k, name in enumerate(self.body_names)}
            X = ca.horzcat(*[p[:, col[m.body]] + ca.mtimes(R[:, 3 * col[m.body] : 3 * col[m.body] + 3], ca.DM(m.position)) for m in markers])
            return ca.Function("marker_positions", [q], [X], ["q"], ["X"])

        return self._cached(key, build)

    def synthesize_markers(self, q, **options):
        """Synthetic marker trajectories from joint angles; see :func:`hand_ocp.skeletal_kinematics.synthesize_markers`."""
        from hand_ocp import skeletal_kinematics

        return skeletal_kinematics.synthesize_markers(self, q, **options)

    def markers_to_angles(self, markers, method="optimal", **options):
        """Joint angles from markers; see :func:`hand_ocp.skeletal_kinematics.markers_to_angles`."""
        from hand_ocp import skeletal_kinematics

        return skeletal_kinematics.markers_to_angles(self, markers, method=method, **options)

    # -- musculotendon kinematics (model 3) --------------------------------------------
    @property
    def muscle_names(self):
        """Path names in the order of ``l_mt`` and the rows of ``J`` (Table 3.2 order)."""
        return [p.name for p in self.muscle_paths]

    @property
    def n_paths(self):
        return len(self.muscle_paths)

    def _require_muscles(self):
        if not self.muscle_paths:
            raise ValueError("this model has no muscle paths; build it with Hand.from_files(urdf, muscle_file)")

    def _length_expr(self, q):
        self._require_muscles()
        p, R = self._pinocchio()["body_placements"](q)
        placements = {name: (p[:, k], R[:, 3 * k : 3 * k + 3]) for k, name in enumerate(self.body_names)}
        return ca.vertcat(*[musculotendon_paths.path_length(path, placements) for path in self.muscle_paths]), placements

    def musculotendon_length_fun(self, compiled=False):
        """``musculotendon_length(q) -> l_mt`` (n_paths,), m: Eq 3.1 with Garner-Pandy wrapping."""

        def build():
            q = ca.SX.sym("q", self.nq)
            return ca.Function("musculotendon_length", [q], [self._length_expr(q)[0]], ["q"], ["l_mt"])

        return self._cached("musculotendon_length", build, compiled)

    def musculotendon_length(self, q):
        """Musculotendon lengths ``l_mt(q)`` (Eq 3.1), m, shape (n_paths,) or (T, n_paths)."""
        return self._evaluate(self.musculotendon_length_fun(), q)

    def moment_arm_fun(self, compiled=False):
        """``moment_arms(q) -> J`` (n_paths, nq), m: ``J = -dl_mt/dq`` (Eq 3.13) by exact AD."""

        def build():
            q = ca.SX.sym("q", self.nq)
            length = self._length_expr(q)[0]
            return ca.Function("moment_arms", [q], [-ca.jacobian(length, q)], ["q"], ["J"])

        return self._cached("moment_arms", build, compiled)

    def moment_arms(self, q):
        """Moment arms ``J(q) = -dl_mt/dq`` (Eq 3.13), m; shape (n_paths, nq) or (T, n_paths, nq)."""
        q = self._vector(q, "q")
        f = self.moment_arm_fun()
        if q.ndim == 1:
            return np.asarray(f(q).full())
        out = f.map(q.shape[0], "serial")(q.T)
        return np.asarray(out.full()).reshape(self.n_paths, q.shape[0], self.nq).transpose(1, 0, 2)

    def lengths_and_moment_arms_fun(self, compiled=False):
        """``lengths_and_moment_arms(q) -> (l_mt, J)`` in one Function (shared subexpressions)."""

        def build():
            q = ca.SX.sym("q", self.nq)
            length = self._length_expr(q)[0]
            return ca.Function("lengths_and_moment_arms", [q], [length, -ca.jacobian(length, q)], ["q"], ["l_mt", "J"])

        return self._cached("lengths_and_moment_arms", build, compiled)

    def musculotendon_velocity_fun(self):
        """``musculotendon_velocity(q, v) -> ldot_mt`` (n_paths,), m/s: ``-J(q) v`` (Eq 3.16)."""

        def build():
            q, v, _ = self._symbols()
            length = self._length_expr(q)[0]
            return ca.Function("musculotendon_velocity", [q, v], [ca.jtimes(length, q, v)], ["q", "v"], ["ldot_mt"])

        return self._cached("musculotendon_velocity", build)

    def musculotendon_velocity(self, q, v):
        """Length change rates ``-J(q) q'`` (Eq 3.16), m/s."""
        return self._evaluate(self.musculotendon_velocity_fun(), q, v)

    def moment_arm_derivative_fun(self):
        """``moment_arm_derivative(q) -> dJ_dq`` (n_paths * nq, nq), m/rad.

        Row ``i * nq + k`` holds ``dJ[i, k] / dq`` (exact second derivatives of ``l_mt``).
        """

        def build():
            q = ca.SX.sym("q", self.nq)
            J = -ca.jacobian(self._length_expr(q)[0], q)
            return ca.Function("moment_arm_derivative", [q], [ca.jacobian(ca.vec(J.T), q)], ["q"], ["dJ_dq"])

        return self._cached("moment_arm_derivative", build)

    def moment_arms_fd(self, q, delta=1e-5, scheme="forward"):
        """Finite-difference moment arms on the same length function (baselines).

        Parameters
        ----------
        q : array_like, shape (nq,)
            rad.
        delta : float
            Step, rad; the thesis uses forward differences with 1e-5 rad (Eq 3.15).
        scheme : {"forward", "central"}

        Returns
        -------
        numpy.ndarray, shape (n_paths, nq)
            ``-(l(q + delta e_k) - l(q)) / delta`` or the central quotient, m.
        """
        q = self._vector(q, "q")
        if q.ndim != 1:
            raise ValueError("moment_arms_fd takes one state q of shape (nq,)")
        if scheme not in ("forward", "central"):
            raise ValueError(f"scheme must be 'forward' or 'central', got {scheme!r}")
        if not delta > 0:
            raise ValueError(f"delta must be positive, got {delta}")
        f = self.musculotendon_length_fun()
        E = np.eye(self.nq) * delta
        if scheme == "forward":
            cols = np.column_stack([q[:, None] + E, q])
            out = np.asarray(f.map(self.nq + 1, "serial")(cols).full())
            return -(out[:, : self.nq] - out[:, -1:]) / delta
        cols = np.column_stack([q[:, None] + E, q[:, None] - E])
        out = np.asarray(f.map(2 * self.nq, "serial")(cols).full())
        return -(out[:, : self.nq] - out[:, self.nq :]) / (2 * delta)

    @property
    def obstacle_names(self):
        """``<path>:<segment>`` of every wrapping obstacle, in :meth:`wrapping_fun` order."""
        return [f"{p.name}:{n}" for p in self.muscle_paths for n in sorted(p.obstacles)]

    def wrapping_fun(self):
        """``wrapping(q) -> w`` (n_obstacles,): 1 where a path wraps its cylinder (Eq 3.6)."""

        def build():
            q = ca.SX.sym("q", self.nq)
            _, placements = self._length_expr(q)
            flags = []
            for p in self.muscle_paths:
                w = musculotendon_paths.wrapping_flags(p, placements)
                flags += [w[n] for n in sorted(p.obstacles)]
            return ca.Function("wrapping", [q], [ca.vertcat(*flags)], ["q"], ["w"])

        return self._cached("wrapping", build)

    # -- musculotendon dynamics (model 4) ----------------------------------------------
    @property
    def rest_posture(self):
        """Rest posture of Eq 3.28 (Task S1: relaxed, all joints extended): q = 0, rad."""
        return np.zeros(self.nq)

    @property
    def hill_parameters(self):
        """:class:`~hand_ocp.musculotendon_dynamics.HillParameters` of every path (l_t,o by Eq 3.28)."""
        if getattr(self, "_hill", None) is None:
            self._require_muscles()
            missing = [p.name for p in self.muscle_paths if not p.hill]
            if missing:
                raise ValueError(f"paths without Hill parameters in the muscle file: {', '.join(missing[:6])}")
            F = np.array([p.hill["max_isometric_force"] for p in self.muscle_paths])
            l_mo = np.array([p.hill["optimal_fiber_length"] for p in self.muscle_paths])
            l_to = musculotendon_dynamics.tendon_slack_lengths(self.musculotendon_length(self.rest_posture), l_mo)
            self._hill = musculotendon_dynamics.HillParameters(F, l_mo, l_to)
        return self._hill

    def normalised_muscle_length_fun(self):
        """``normalised_muscle_length(q) -> l_m / l_m,o`` (Eqs 3.19a, 3.24)."""

        def build():
            q = ca.SX.sym("q", self.nq)
            hp = self.hill_parameters
            l_m = self._length_expr(q)[0] - ca.DM(hp.tendon_slack_length)
            return ca.Function("normalised_muscle_length", [q], [l_m / ca.DM(hp.optimal_fiber_length)], ["q"], ["l_m_norm"])

        return self._cached("normalised_muscle_length", build)

    def normalised_muscle_length(self, q):
        """``l_m / l_m,o`` of every path, shape (n_paths,) or (T, n_paths)."""
        return self._evaluate(self.normalised_muscle_length_fun(), q)

    def muscle_force_fun(self, model="hill"):
        """``muscle_force(u, q, v) -> F_mt`` (n_paths,), N: Eq 3.21 (``model="ideal"``: u F_max)."""

        def build():
            u = ca.SX.sym("u", self.n_paths)
            q, v, _ = self._symbols()
            length = self._length_expr(q)[0]
            F = musculotendon_dynamics.muscle_force_expr(u, length, ca.jtimes(length, q, v), self.hill_parameters, model)
            return ca.Function(f"muscle_force_{model}", [u, q, v], [F], ["u", "q", "v"], ["F_mt"])

        return self._cached(f"muscle_force_{model}", build)

    def muscle_force(self, u, q, v, model="hill"):
        """Musculotendon forces for activations ``u`` (n_paths,) at state (q, v), N (Eq 3.21)."""
        u = np.asarray(u, dtype=float)
        if u.shape != (self.n_paths,) or not np.all(np.isfinite(u)):
            raise ValueError(f"u must be {self.n_paths} finite activations in Hand.muscle_names order, got shape {u.shape}")
        q, v = self._vector(q, "q"), self._vector(v, "v")
        return np.asarray(self.muscle_force_fun(model)(u, q, v).full()).ravel()

    def estimate_activations(self, t, q, v=None, a=None, mode="frame", dofs=None, **options):
        """Muscle activations by static optimisation (Eq 3.31); see :mod:`hand_ocp.activation_estimation`."""
        from hand_ocp import activation_estimation

        return activation_estimation.estimate(self, t, q, v, a, mode=mode, dofs=dofs, **options)

    # -- tables ------------------------------------------------------------------------
    def dof_table(self):
        """Rows (index, name, label, lower °, upper °, axis sign, passive, source) of the DoFs."""
        rows = []
        model = self.pinocchio_model
        for i, name in enumerate(self.joint_names):
            dof = self.dofs[i] if self.dofs is not None else None
            rows.append(
                {
                    "q": i + 1,
                    "name": name,
                    "label": dof.label if dof else "",
                    "lower_deg": float(np.degrees(model.lowerPositionLimit[i])),
                    "upper_deg": float(np.degrees(model.upperPositionLimit[i])),
                    "passive": bool(dof.passive) if dof else False,
                    "range_source": dof.limit_source if dof else "URDF",
                    "passive_torque": self.passive_parameters.sources[i],
                }
            )
        return rows
