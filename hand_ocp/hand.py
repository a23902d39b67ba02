"""``Hand``: the model users meet. It holds one URDF model, its constants, and its Functions.

A ``Hand`` is immutable, like a Pinocchio ``Model``: everything its cached
``casadi.Function`` graphs are built from (the URDF, gravity, passive parameters, muscle
paths) is fixed at construction, and assigning a public attribute raises. Variants are new
objects: :meth:`Hand.with_passive`, :meth:`Hand.with_gravity`, :meth:`Hand.with_tendon_slack`.
"""

from __future__ import annotations

import functools
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

from hand_ocp import activation_estimation, capacity, checks, coordinate_map, kinematics, musculotendon_dynamics, musculotendon_paths, osim, skeletal_dynamics, symbolic
from hand_ocp.frozen import readonly
from hand_ocp.model import anthropometry, muscle_design, muscle_file, urdf
from hand_ocp.symbolic import bridge
from hand_ocp.symbolic.cache import cached_function
from hand_ocp.symbolic.evaluate import evaluate, homogeneous

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
"""Gravity in {BH}, m/s²: along -z of {BH}, i.e. the hand palm-down on a table with the
fingers horizontal (thesis Fig 2.8 posture)."""


def _marker_key(self, markers=None):
    return None if markers is None else tuple(m.key() for m in markers)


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
    dofs : tuple of urdf.Joint or None
        Joint table (labels, ranges, sources) for generated models.
    geometry : urdf.HandGeometry or None
        The generating geometry (None for a user URDF).
    gravity_vector : numpy.ndarray, shape (3,)
        m/s² in the base frame, read-only (:meth:`with_gravity` for another).
    passive_parameters : skeletal_dynamics.PassiveParameters
        Read-only (:meth:`with_passive` for others).
    muscle_paths : tuple of musculotendon_paths.MusclePath
    tendon_slack : {"flexor_range", "rest", "operating_range"}
        How :attr:`hill_parameters` chooses ``l_t,o`` (:meth:`with_tendon_slack`).

    Examples
    --------
    >>> import numpy as np
    >>> from hand_ocp import Hand
    >>> hand = Hand.default()
    >>> hand.nq, len(hand.path_names)
    (26, 47)
    >>> tau = hand.joint_torque(np.zeros(hand.nq), np.zeros(hand.nq), np.zeros(hand.nq))
    >>> bool(np.isfinite(tau).all())
    True
    """

    def __init__(self, urdf_text, *, urdf_path=None, dofs=None, gravity=DEFAULT_GRAVITY, side="right", description="", muscles=None,
                 reference_lengths=None, geometry=None, passive="thesis", tendon_slack="flexor_range", muscle_paths=None, import_report=(), coordinate_map=None, markers=None):  # fmt: skip
        d = self.__dict__
        d["side"] = checks.side(side)
        d["description"] = description
        d["urdf_text"] = urdf_text
        try:
            model = pin.buildModelFromXML(urdf_text)
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError from C++
            raise ValueError(f"cannot build a Pinocchio model from this URDF: {exc}") from exc
        if model.nq != model.nv or any(model.joints[i].nq != 1 for i in range(1, model.njoints)):
            raise ValueError("hand_ocp models need single-DoF (revolute/prismatic) joints only")
        if model.nq == 0:
            raise ValueError("the URDF has no movable joint")
        gravity = np.asarray(gravity, dtype=float).reshape(-1)
        if gravity.shape != (3,) or not np.all(np.isfinite(gravity)):
            raise ValueError(f"gravity must be 3 finite numbers (m/s²), got {gravity}")
        model.gravity.linear = gravity
        d["pinocchio_model"], d["gravity_vector"], d["coordinate_map"] = model, readonly(gravity), coordinate_map
        d["_joint_names"] = tuple(model.names[i] for i in range(1, model.njoints)) if coordinate_map is None else coordinate_map.names
        d["nq"] = len(self._joint_names)
        if dofs is not None and [j.name for j in dofs] != list(self._joint_names):
            raise ValueError("the DoF table does not match the joint order Pinocchio read from the URDF")
        d["dofs"] = None if dofs is None else tuple(dofs)
        d["geometry"] = geometry
        d["urdf_path"] = Path(urdf_path) if urdf_path is not None else bridge.cached_urdf(urdf_text, model.name)
        d["passive_parameters"] = skeletal_dynamics.PassiveParameters.of(passive, self._joint_names)
        if tendon_slack not in ("rest", "operating_range", "flexor_range"):
            raise ValueError(f"tendon_slack must be 'rest' (Eq 3.28), 'operating_range' (Eq 3.29 over the joint sample) or 'flexor_range', got {tendon_slack!r}")
        d["tendon_slack"] = tendon_slack
        d["_function_cache"], d["_derived"] = {}, {}
        d["muscle_file"] = None if muscles is None else Path(muscles)
        d["_init"] = dict(urdf_text=urdf_text, urdf_path=urdf_path, dofs=dofs, gravity=gravity, side=side, description=description,
                          muscles=muscles, reference_lengths=reference_lengths, geometry=geometry, passive=self.passive_parameters, tendon_slack=tendon_slack,
                          muscle_paths=muscle_paths, import_report=import_report, coordinate_map=coordinate_map, markers=markers)  # fmt: skip
        d["import_report"], d["_markers"] = tuple(import_report), None if markers is None else tuple(markers)
        paths = () if muscle_paths is None else tuple(muscle_paths)
        if muscles is not None:
            links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
            chain = functools.partial(musculotendon_paths.on_chain, model)
            rest = musculotendon_paths.numeric_placements(model, np.zeros(model.nq))
            paths = tuple(muscle_file.load(muscles, links, reference_lengths, side=self.side, on_chain=chain, rest_placements=rest))
        d["muscle_paths"] = musculotendon_paths.check_coordinates(paths, self._joint_names)

    def __setattr__(self, name, value):
        raise AttributeError(f"Hand is immutable ({name!r} cannot be set); use Hand.with_passive(...) or Hand.with_gravity(...) for variants")

    # -- construction ------------------------------------------------------------------
    @classmethod
    def from_geometry(cls, geometry, upper_limb=False, gravity=DEFAULT_GRAVITY, description="", passive="thesis"):
        """A hand (or upper limb) from an explicit :class:`hand_ocp.model.urdf.HandGeometry`.

        Use it to set subject-specific values: ``BH_T_BT`` of Eq 2.5 (``bt_angles``,
        ``bt_origin``), D-H offsets ``d_k`` (``dh_offsets``), ray bases or bones.
        """
        description = description or f"{'33-DoF upper limb' if upper_limb else '26-DoF hand'}, {geometry.side}, custom geometry"
        tree, text = urdf.build(geometry, upper_limb)
        muscles = muscle_design.DEFAULT_FILE if muscle_design.DEFAULT_FILE.exists() else None
        return cls(text, dofs=tree.dofs, gravity=gravity, side=geometry.side, description=description, muscles=muscles,
                   reference_lengths=anthropometry.reference_lengths(geometry), geometry=geometry, passive=passive)  # fmt: skip

    @classmethod
    def default(cls, side="right", gravity=DEFAULT_GRAVITY, passive="thesis"):
        """The thesis hand: 26 DoF, Table 2.5 anthropometry (hand length 180 mm)."""
        geometry = replace(urdf.HandGeometry.default(), side=checks.side(side))
        return cls.from_geometry(geometry, gravity=gravity, description=f"26-DoF {side} hand, thesis Table 2.5", passive=passive)

    @classmethod
    def from_hand_length(cls, hand_length, side="right", hand_breadth=None, gravity=DEFAULT_GRAVITY, passive="thesis"):
        """A 26-DoF hand scaled to ``hand_length`` (m): Buchholz et al. (1992) + Eq 2.30.

        Parameters
        ----------
        hand_length : float
            Distal wrist crease to the tip of the middle finger, m.
        hand_breadth : float, optional
            Across MCP2-MCP5, m; default 0.45 x hand length.
        """
        hand_length = anthropometry.check_hand_length(hand_length)
        geometry = replace(urdf.HandGeometry.default(anthropometry.scaled_segments(hand_length), hand_length, hand_breadth), side=checks.side(side))
        return cls.from_geometry(geometry, gravity=gravity, description=f"26-DoF {side} hand, HL = {hand_length * 1e3:.1f} mm", passive=passive)

    @classmethod
    def upper_limb(cls, side="right", hand_length=None, gravity=DEFAULT_GRAVITY, passive="thesis"):
        """The 33-DoF variant: shoulder 3, elbow 2 (incl. pronation), wrist 2, hand 26.

        The world frame is thorax-fixed (x anterior, y left, z up); gravity defaults to
        -z of that frame.
        """
        hl = None if hand_length is None else anthropometry.check_hand_length(hand_length)
        geometry = urdf.HandGeometry.default() if hl is None else urdf.HandGeometry.default(anthropometry.scaled_segments(hl), hl)
        geometry = replace(geometry, side=checks.side(side))
        return cls.from_geometry(geometry, upper_limb=True, gravity=gravity, description=f"33-DoF {side} upper limb", passive=passive)

    @classmethod
    def from_urdf(cls, path, gravity=None, side="right", muscles=None, passive=None):
        """Any URDF with revolute joints (and optionally a muscle file). ``gravity`` and ``passive``
        (``"thesis"``: Tables 2.6/2.8 by joint name; ``"none"``; a file) default to a version-2
        muscle file's, else to :data:`DEFAULT_GRAVITY` and ``"thesis"`` (docs/muscle_file.md)."""
        gravity, passive = muscle_file.model_defaults(muscles, gravity, passive, DEFAULT_GRAVITY)
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"cannot read URDF {path}: {getattr(exc, 'strerror', None) or 'not a UTF-8 text file'}") from exc
        urdf.validate_urdf(full := urdf.complete_limits(text))  # a completed copy is cached, the file untouched
        return cls(full, urdf_path=path if full == text else None, gravity=gravity, side=side, description=f"URDF {path.name}", muscles=muscles, passive=passive)

    @classmethod
    def from_files(cls, urdf_path, muscles, gravity=None, side="right", passive=None):
        """A user model: a URDF and a muscle file (format of :mod:`hand_ocp.model.muscle_file`)."""
        return cls.from_urdf(urdf_path, gravity=gravity, side=side, muscles=muscles, passive=passive)

    @classmethod
    def from_osim(cls, path, gravity=None, passive="none", unsupported_wraps="error"):
        """An OpenSim ``.osim`` model read by :func:`hand_ocp.osim.read` (coordinates, bodies, muscles,
        gravity unless ``gravity`` is given; passive joint torques ``"none"`` unless asked for);
        :attr:`import_report` lists what was mapped, approximated or dropped."""
        imported = osim.read(path, unsupported_wraps=unsupported_wraps)
        hand = cls(imported.urdf_text, gravity=imported.gravity if gravity is None else gravity, description=f"OpenSim model {imported.name} ({Path(path).name})", passive=passive, tendon_slack="rest",
                   muscle_paths=imported.paths, import_report=imported.report, coordinate_map=imported.coordinate_map, markers=[kinematics.Marker(*m) for m in imported.markers])  # fmt: skip
        if hand.joint_names != list(imported.coordinates):
            raise osim.OsimError(f"{Path(path).name}: the kinematic tree orders the coordinates {hand.joint_names}, not as the file's {list(imported.coordinates)} ({osim.NOT_YET})")
        return hand

    def with_passive(self, passive):
        """A copy with other passive joint torques: ``"thesis"``, ``"none"`` or a ``PassiveParameters``."""
        return type(self)(**{**self._init, "passive": passive})

    def with_gravity(self, gravity):
        """A copy of this hand with another gravity vector (m/s², base frame)."""
        return type(self)(**{**self._init, "gravity": gravity})

    def with_tendon_slack(self, tendon_slack):
        """A copy with tendon slack lengths by ``"rest"`` (Eq 3.28, the thesis), ``"operating_range"`` or ``"flexor_range"``."""
        return type(self)(**{**self._init, "tendon_slack": tendon_slack})

    def __repr__(self):
        return f"Hand({self.description or self.urdf_path.name}, nq={self.nq}, backend={symbolic.backend_name()!r})"

    # -- names -------------------------------------------------------------------------
    @property
    def joint_names(self):
        """Joint names in the order of ``q`` (a new list each call)."""
        return list(self._joint_names)

    @property
    def path_names(self):
        """Musculotendon path names in the order of ``l_mt`` and the rows of ``J`` (Table 3.2)."""
        return [p.name for p in self.muscle_paths]

    @property
    def muscle_names(self):
        """Deprecated alias of :attr:`path_names` (the 47 path names, not the 27 muscles)."""
        checks.deprecated("Hand.muscle_names", "Hand.path_names")
        return self.path_names

    @property
    def muscles(self):
        """The 27 muscles, in order of first appearance in :attr:`path_names`."""
        return list(dict.fromkeys(p.muscle for p in self.muscle_paths))

    n_paths = property(lambda self: len(self.muscle_paths), doc="Number of musculotendon paths.")

    @property
    def body_names(self):
        """Links in the column order of :meth:`body_placements_fun`."""
        return self._pinocchio()[1]

    # -- evaluation --------------------------------------------------------------------
    def out_of_range(self, q, tolerance=1e-9):
        """Names of joints whose angle lies outside the range of motion in any row of ``q``."""
        q = np.atleast_2d(checks.states(q, self._joint_names, "q"))
        lo, hi = self.limits
        bad = ((q < lo - tolerance) | (q > hi + tolerance)).any(axis=0)
        return [n for n, b in zip(self._joint_names, bad) if b]

    def _evaluate(self, fun, *arrays, names=("q", "v", "a"), matrix=None):
        """Evaluate ``fun`` on checked single states or trajectories (see :func:`symbolic.evaluate.evaluate`)."""
        arrays = [checks.states(x, self._joint_names, n) for x, n in zip(arrays, names)]
        if any(x.shape != arrays[0].shape for x in arrays):
            raise ValueError("all inputs must be single states (nq,) or trajectories with the same number of rows (T, nq)")
        return evaluate(fun, *arrays, matrix=matrix)

    limits = property(lambda self: (self.pinocchio_model.lowerPositionLimit, self.pinocchio_model.upperPositionLimit) if self.coordinate_map is None
                      else (self.coordinate_map.lower, self.coordinate_map.upper), doc="``(lower, upper)`` of every coordinate, rad (or m), each (nq,).")  # fmt: skip

    def _pinocchio(self):
        if "pinocchio" not in self._derived:
            funs, names = symbolic.load_functions(self.urdf_text, self.pinocchio_model, self.gravity_vector)
            cmap = self.coordinate_map
            self._derived["pinocchio"] = (funs if cmap is None else coordinate_map.mapped_functions(funs, cmap)), names
        return self._derived["pinocchio"]

    def _symbols(self):
        return ca.SX.sym("q", self.nq), ca.SX.sym("v", self.nq), ca.SX.sym("a", self.nq)

    def _function(self, name, inputs, output, build):
        """The Function ``name`` of ``build(*symbols)``, its inputs named from "qva" (SX)."""
        syms = [dict(zip("qva", self._symbols()))[i] for i in inputs]
        return ca.Function(name, syms, [build(*syms)], list(inputs), [output])

    # -- skeletal dynamics (model 2) ---------------------------------------------------
    @cached_function(compilable=True)
    def inverse_dynamics_fun(self):
        """``inverse_dynamics(q, v, a) -> tau``: link torque ``M q'' + c + g`` (Eq 2.29b), N·m.

        Pinocchio's RNEA on ``casadi.SX``. ``compiled=True`` returns the same graph as
        generated, compiled C.
        """
        return self._function("inverse_dynamics", "qva", "tau", self._pinocchio()[0]["rnea"])

    def inverse_dynamics(self, q, v, a):
        """Link torque ``tau_Link = M(q) q'' + c(q, q') + g(q)`` (Eq 2.29b), N·m, from ``q`` (rad),
        ``v`` (rad/s), ``a`` (rad/s²), each of shape (nq,) or (T, nq); same shape out."""
        return self._evaluate(self.inverse_dynamics_fun(), q, v, a)

    @cached_function(compilable=True)
    def mass_matrix_fun(self):
        """``mass_matrix(q) -> M`` (nq, nq), kg·m²: Pinocchio's CRBA on ``casadi.SX``."""
        return self._function("mass_matrix", "q", "M", self._pinocchio()[0]["mass_matrix"])

    def mass_matrix(self, q):
        """Joint-space inertia matrix ``M(q)``, kg·m²: shape (nq, nq), or (T, nq, nq) for (T, nq) input."""
        return self._evaluate(self.mass_matrix_fun(), q, matrix=True)

    @cached_function(compilable=True)
    def gravity_fun(self):
        """``gravity(q) -> g``: generalised gravity ``g(q)`` (Eq 2.29b), N·m."""
        return self._function("gravity", "q", "g", self._pinocchio()[0]["gravity"])

    def gravity(self, q):
        """Generalised gravity torque ``g(q)``, N·m."""
        return self._evaluate(self.gravity_fun(), q)

    @cached_function
    def body_placements_fun(self):
        """``body_placements(q) -> (p, R)``: p (3, n_bodies) m, R (3, 3 n_bodies); see :attr:`body_names`."""
        q = ca.SX.sym("q", self.nq)
        p, R = self._pinocchio()[0]["body_placements"](q)
        return ca.Function("body_placements", [q], [p, R], ["q"], ["p", "R"])

    def body_placements(self, q):
        """Base-frame placement of every link from ``q`` (rad, (nq,) or (T, nq)): a dict keyed by link
        name of homogeneous transforms (m), shape (4, 4) or (T, 4, 4)."""
        q = checks.states(q, self._joint_names, "q")
        p, R = self._evaluate(self.body_placements_fun(), np.atleast_2d(q), matrix=True)  # (T, 3, n), (T, 3, 3n)
        return homogeneous(p, R, self.body_names, single=q.ndim == 1)

    @cached_function
    def frame_jacobian_fun(self, frame):
        """``frame_jacobian(q) -> J`` (6, nq): linear (rows 0-2, m/rad) and angular (rows 3-5, 1) velocity
        of the origin of link ``frame``, in {BH} axes, per unit joint velocity (Pinocchio's
        LOCAL_WORLD_ALIGNED frame Jacobian), by AD of the placements."""
        if frame not in self.body_names:
            raise ValueError(f"unknown frame {frame!r}; see Hand.body_names (fingertips are '<finger>_tip')")
        k, q = self.body_names.index(frame), ca.SX.sym("q", self.nq)
        p, R = self._pinocchio()[0]["body_placements"](q)
        Rk = R[:, 3 * k : 3 * k + 3]
        dR = ca.jacobian(ca.vec(Rk), q)
        W = [ca.mtimes(ca.reshape(dR[:, j], 3, 3), Rk.T) for j in range(self.nq)]  # skew(omega_j)
        Jw = ca.horzcat(*[ca.vertcat(w[2, 1], w[0, 2], w[1, 0]) for w in W])
        return ca.Function(f"frame_jacobian_{frame}", [q], [ca.vertcat(ca.jacobian(p[:, k], q), Jw)], ["q"], ["J"])

    def frame_jacobian(self, q, frame):
        """Frame Jacobian of :meth:`frame_jacobian_fun`: shape (6, nq), or (T, 6, nq) for (T, nq) input."""
        return self._evaluate(self.frame_jacobian_fun(frame), q, matrix=True)

    @cached_function
    def damping_torque_fun(self):
        """``damping_torque(v) -> tau_d``: the thesis' ``K q'`` (Eq 2.31, Table 2.6), N·m."""
        return self._function("damping_torque", "v", "tau_d", lambda v: skeletal_dynamics.damping_torque_expr(v, self.passive_parameters))

    def damping_torque(self, v):
        """Thesis damping torque ``tau_d = K q'`` (Eq 2.31), N·m: the torque that overcomes damping."""
        return self._evaluate(self.damping_torque_fun(), v, names=("v",))

    @cached_function
    def stiffness_torque_fun(self):
        """``stiffness_torque(q) -> tau_s``: Eqs 2.32-2.33 (Table 2.8), the torque the tissues apply, N·m."""
        return self._function("stiffness_torque", "q", "tau_s", lambda q: skeletal_dynamics.stiffness_torque_expr(q, self.passive_parameters))

    def stiffness_torque(self, q):
        """Stiffness torque ``tau_s(q)`` the tissues apply (Eqs 2.32-2.33), N·m."""
        return self._evaluate(self.stiffness_torque_fun(), q)

    @cached_function
    def passive_torque_fun(self):
        """``passive_torque(q, v) -> tau_p``: ``-K v + tau_s(q)``, the torque the tissues apply, N·m."""
        return self._function("passive_torque", "qv", "tau_p", lambda q, v: skeletal_dynamics.passive_torque_expr(q, v, self.passive_parameters))

    def passive_torque(self, q, v):
        """Torque the passive tissues apply to each joint, ``-K q' + tau_s(q)``, N·m."""
        return self._evaluate(self.passive_torque_fun(), q, v)

    @cached_function(compilable=True)
    def joint_torque_fun(self, convention="physical"):
        """``joint_torque(q, v, a) -> tau``: torque the muscles must supply (Eq 2.29), N·m.

        ``convention="physical"`` (default): ``tau_Link + K v - tau_s(q)``;
        ``convention="thesis"``: Eq 2.29b as printed, ``tau_Link + K v + tau_s(q)``.
        """
        if convention not in ("physical", "thesis"):
            raise ValueError(f"convention must be 'physical' or 'thesis', got {convention!r}")
        rnea = self._pinocchio()[0]["rnea"]
        return self._function(f"joint_torque_{convention}", "qva", "tau",
                              lambda q, v, a: skeletal_dynamics.joint_torque_expr(rnea(q, v, a), q, v, self.passive_parameters, convention))  # fmt: skip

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
        """An imported model's ``MarkerSet``, else the Fig 2.7 markers (:func:`hand_ocp.kinematics.default_marker_set`), a tuple."""
        if self._markers is None and "marker_set" not in self._derived:
            self._derived["marker_set"] = tuple(kinematics.default_marker_set(self))
        return self._markers if self._markers is not None else self._derived["marker_set"]

    @cached_function(key=_marker_key)
    def marker_positions_fun(self, markers=None):
        """``marker_positions(q) -> X`` (3, n_markers): markers in the base frame, m."""
        markers = self.marker_set if markers is None else list(markers)
        q = ca.SX.sym("q", self.nq)
        pl = self._placements(q)
        X = ca.horzcat(*[pl[m.body][0] + ca.mtimes(pl[m.body][1], ca.DM(m.position)) for m in markers])
        return ca.Function("marker_positions", [q], [X], ["q"], ["X"])

    def marker_positions(self, q, markers=None):
        """Marker positions in the base frame, m: shape (n_markers, 3), or (T, n_markers, 3)."""
        X = self._evaluate(self.marker_positions_fun(markers), q, matrix=True)
        return X.T if X.ndim == 2 else X.transpose(0, 2, 1)

    def synthesize_markers(self, q, **options):
        """Synthetic marker trajectories from joint angles; see :func:`hand_ocp.kinematics.synthesize_markers`."""
        return kinematics.synthesize_markers(self, q, **options)

    def markers_to_angles(self, markers, method="optimal", **options):
        """Joint angles from markers; see :func:`hand_ocp.kinematics.markers_to_angles`."""
        return kinematics.markers_to_angles(self, markers, method=method, **options)

    # -- musculotendon kinematics (model 3) --------------------------------------------
    def _require_muscles(self):
        if not self.muscle_paths:
            raise ValueError("this model has no muscle paths; build it with Hand.from_files(urdf, muscle_file)")

    def _placements(self, q):
        p, R = self._pinocchio()[0]["body_placements"](q)
        return {name: (p[:, k], R[:, 3 * k : 3 * k + 3]) for k, name in enumerate(self.body_names)}

    def _angle(self, q):  # name -> q[index], for the moving points of the paths
        return lambda name: q[self.joint_names.index(name)]

    def _length_expr(self, q):  # the graph of musculotendon_length_fun, built once, inlined on q
        return self.musculotendon_length_fun()(q)

    @cached_function(compilable=True)
    def musculotendon_length_fun(self):
        """``musculotendon_length(q) -> l_mt`` (n_paths,), m: Eq 3.1 with Garner-Pandy wrapping."""
        self._require_muscles()
        paths = lambda q, placements, angle: ca.vertcat(*[musculotendon_paths.path_length(p, placements, angle) for p in self.muscle_paths])  # noqa: E731
        return self._function("musculotendon_length", "q", "l_mt", lambda q: paths(q, self._placements(q), self._angle(q)))

    def musculotendon_length(self, q):
        """Musculotendon lengths ``l_mt(q)`` (Eq 3.1), m, shape (n_paths,) or (T, n_paths)."""
        return self._evaluate(self.musculotendon_length_fun(), q)

    @cached_function(compilable=True)
    def moment_arms_fun(self):
        """``moment_arms(q) -> J`` (n_paths, nq), m: ``J = -dl_mt/dq`` (Eq 3.13) by exact AD."""
        return self._function("moment_arms", "q", "J", lambda q: -ca.jacobian(self._length_expr(q), q))

    def moment_arms(self, q):
        """Moment arms ``J(q) = -dl_mt/dq`` (Eq 3.13), m; shape (n_paths, nq) or (T, n_paths, nq)."""
        return self._evaluate(self.moment_arms_fun(), q, matrix=True)

    @cached_function(compilable=True)
    def lengths_and_moment_arms_fun(self):
        """``lengths_and_moment_arms(q) -> (l_mt, J)`` in one Function (shared subexpressions)."""
        q = ca.SX.sym("q", self.nq)
        length = self._length_expr(q)
        return ca.Function("lengths_and_moment_arms", [q], [length, -ca.jacobian(length, q)], ["q"], ["l_mt", "J"])

    @cached_function
    def musculotendon_velocity_fun(self):
        """``musculotendon_velocity(q, v) -> ldot_mt`` (n_paths,), m/s: ``-J(q) v`` (Eq 3.16)."""
        return self._function("musculotendon_velocity", "qv", "ldot_mt", lambda q, v: ca.jtimes(self._length_expr(q), q, v))

    def musculotendon_velocity(self, q, v):
        """Length change rates ``-J(q) q'`` (Eq 3.16), m/s."""
        return self._evaluate(self.musculotendon_velocity_fun(), q, v)

    @cached_function
    def moment_arm_derivative_fun(self):
        """``moment_arm_derivative(q) -> dJ_dq`` (n_paths * nq, nq), m/rad.

        Row ``i * nq + k`` holds ``dJ[i, k] / dq`` (exact second derivatives of ``l_mt``).
        """
        return self._function("moment_arm_derivative", "q", "dJ_dq", lambda q: ca.jacobian(ca.vec(-ca.jacobian(self._length_expr(q), q).T), q))

    def moment_arm_derivative(self, q):
        """``dJ[i, k] / dq[m]``, m/rad: shape (n_paths, nq, nq), or (T, n_paths, nq, nq)."""
        q = checks.states(q, self._joint_names, "q")
        D = self._evaluate(self.moment_arm_derivative_fun(), np.atleast_2d(q), matrix=True)  # (T, n_paths nq, nq)
        D = D.reshape(D.shape[0], self.n_paths, self.nq, self.nq)
        return D[0] if q.ndim == 1 else D

    def moment_arms_fd(self, q, delta=1e-5, scheme="forward"):
        """Finite-difference moment arms on the same length function (baselines): ``scheme`` "forward"
        (the thesis' Eq 3.15, ``delta`` = 1e-5 rad) or "central"; shape of :meth:`moment_arms`, m."""
        return musculotendon_paths.moment_arms_fd(self.musculotendon_length_fun(), checks.states(q, self._joint_names, "q"), delta, scheme)

    @property
    def obstacle_names(self):
        """``<path>:<segment>`` of every wrapping obstacle, in :meth:`wrapping_fun` order."""
        return [f"{p.name}:{n}" for p in self.muscle_paths for n in sorted(p.obstacles)]

    @cached_function
    def wrapping_fun(self):
        """``wrapping(q) -> w`` (n_obstacles,): wrap flags 1, 0, 2 or -1 (see :meth:`wrapping`), Eq 3.6."""
        q = ca.SX.sym("q", self.nq)
        self._require_muscles()
        placements, angle = self._placements(q), self._angle(q)
        flags = [musculotendon_paths.wrapping_flags(p, placements, angle) for p in self.muscle_paths if p.obstacles]
        return ca.Function("wrapping", [q], [ca.vertcat(*flags)], ["q"], ["w"])

    def wrapping(self, q):
        """Wrap flags, int: shape (n_obstacles,) or (T, n_obstacles), in :attr:`obstacle_names` order.

        1 wrapped, 0 clear, 2 wrapped beyond half a turn, -1 a bounding point inside the
        cylinder (:mod:`hand_ocp.musculotendon_paths`); a RuntimeWarning names the
        obstacles flagged -1 or 2.
        """
        flags = np.rint(self._evaluate(self.wrapping_fun(), q)).astype(int)
        musculotendon_paths.warn_about_flags(flags, self.obstacle_names)
        return flags

    # -- musculotendon dynamics (model 4) ----------------------------------------------
    @property
    def rest_posture(self):
        """Rest posture of Eq 3.28 (Task S1: relaxed, all joints extended): q = 0, rad."""
        return np.zeros(self.nq)

    @property
    def hill_parameters(self):
        """:class:`~hand_ocp.musculotendon_dynamics.HillParameters` of every path; ``l_t,o`` by
        Eq 3.28 (``tendon_slack="rest"``), over the joint sample (``"operating_range"``), or over
        it for the FDS and FDP only and by Eq 3.28 for the rest (``"flexor_range"``, the default)."""
        if "hill" not in self._derived:
            self._require_muscles()
            span, ranged = None, None
            given = all(p.hill is not None and "tendon_slack_length" in p.hill for p in self.muscle_paths)
            if self.tendon_slack != "rest" and not given:  # the span only calibrates slack lengths not given
                span = musculotendon_dynamics.length_span(self.musculotendon_length_fun(compiled=True), *self.limits)
            if self.tendon_slack == "flexor_range":
                ranged = np.array([p.muscle in musculotendon_dynamics.RANGED_MUSCLES for p in self.muscle_paths])
            self._derived["hill"] = musculotendon_dynamics.HillParameters.from_paths(self.muscle_paths, self.musculotendon_length(self.rest_posture), span, ranged)
        return self._derived["hill"]

    @cached_function
    def normalised_muscle_length_fun(self):
        """``normalised_muscle_length(q) -> l_m / l_m,o`` (Eqs 3.19a, 3.24)."""
        hp = self.hill_parameters
        return self._function("normalised_muscle_length", "q", "l_m_norm",
                              lambda q: musculotendon_dynamics.normalised_fibre_length(self._length_expr(q), hp))  # fmt: skip

    def normalised_muscle_length(self, q):
        """``l_m / l_m,o`` of every path, shape (n_paths,) or (T, n_paths)."""
        return self._evaluate(self.normalised_muscle_length_fun(), q)

    @cached_function
    def muscle_force_fun(self, model="hill"):
        """``muscle_force(u, q, v) -> F_mt`` (n_paths,), N: Eq 3.21 (``model="ideal"``: u F_max)."""
        u = ca.SX.sym("u", self.n_paths)
        q, v, _ = self._symbols()
        length = self._length_expr(q)
        F = musculotendon_dynamics.muscle_force_expr(u, length, ca.jtimes(length, q, v), self.hill_parameters, model)
        return ca.Function(f"muscle_force_{model}", [u, q, v], [F], ["u", "q", "v"], ["F_mt"])

    def muscle_force(self, u, q, v, model="hill"):
        """Musculotendon forces (Eq 3.21), N.

        Parameters
        ----------
        u : array_like, shape (n_paths,) or (T, n_paths)
            Activations in [0, 1], in :attr:`path_names` order.
        q, v : array_like, shape (nq,) or (T, nq)
            rad, rad/s.

        Returns
        -------
        numpy.ndarray, shape (n_paths,) or (T, n_paths)
        """
        u = musculotendon_dynamics.check_activations(u, self.n_paths)
        q, v = checks.states(q, self._joint_names, "q"), checks.states(v, self._joint_names, "v")
        if not (u.ndim == q.ndim == v.ndim) or (u.ndim == 2 and not (u.shape[0] == q.shape[0] == v.shape[0])):
            raise ValueError("u, q and v must all be single states or trajectories with the same number of rows")
        return evaluate(self.muscle_force_fun(model), u, q, v, matrix=False)

    def estimate_activations(self, t, q, v=None, a=None, mode="frame", dofs=None, **options):
        """Muscle activations by static optimisation (Eq 3.31); see :mod:`hand_ocp.activation_estimation`."""
        return activation_estimation.estimate(self, t, q, v, a, mode=mode, dofs=dofs, **options)

    # -- what the muscles can do (hand_ocp.capacity) ------------------------------------
    def torque_capacity(self, q, v=None, dofs=None, balance="others", **options):
        """Largest positive and negative muscle torque per DoF, by LP; see :func:`hand_ocp.capacity.torque_capacity`."""
        return capacity.torque_capacity(self, q, v, dofs=dofs, balance=balance, **options)

    def fingertip_force_capacity(self, q, finger, directions=("palmar", "dorsal", "distal", "radial", "ulnar"), **options):
        """Largest fingertip force per direction (N, {BH}); see :func:`hand_ocp.capacity.fingertip_force_capacity`."""
        return capacity.fingertip_force_capacity(self, q, finger, directions, **options)

    def feasible_force_set(self, q, finger, **options):
        """The fingertip feasible force set; see :func:`hand_ocp.capacity.feasible_force_set`."""
        return capacity.feasible_force_set(self, q, finger, **options)
