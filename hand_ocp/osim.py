"""Reading OpenSim ``.osim`` models: ``read(path)`` gives the URDF, muscle paths, gravity and
coordinate map that :meth:`hand_ocp.Hand.from_osim` builds a model from (docs/osim.md has
the full table of what is read, approximated and refused, and the checks against OpenSim).
The XML is parsed with the standard library (``opensim``'s bundled libcasadi clashes with CasADi's).

* **Gravity** from ``<gravity>`` (m/s², ground frame); ground is the URDF root link ``ground``.
* **Bodies**: mass, mass centre, inertia about the mass centre. Each body's link frame is its
  parent joint's child frame; everything fixed in the body is re-expressed in it.
* **Joints**: ``WeldJoint``, ``PinJoint``, ``SliderJoint``, ``UniversalJoint``, ``GimbalJoint``,
  ``PlanarJoint`` (Simbody's axes), and ``CustomJoint`` as a chain of prismatic then revolute URDF joints,
  constants as fixed offsets. Where every axis is ``LinearFunction(1, b)`` of its own coordinate the URDF
  joints are the coordinates; otherwise (a ``PlanarJoint``, ``SimmSpline``, scaled ``LinearFunction``,
  ``PolynomialFunction``, ``MultiplierFunction``, a coordinate on several axes, ``CoordinateCouplerConstraint``)
  the joint angles are a ``casadi.Function`` of the independent coordinates
  (:class:`hand_ocp.coordinate_map.CoordinateMap`). Locked coordinates are fixed at their default.
* **Muscles** of the four common types: max isometric force, optimal fibre length, tendon
  slack and pennation used as given, in hand_ocp's rigid-tendon Hill model (approximated).
* **Markers** of the ``MarkerSet`` (on bodies or ground), for marker inverse kinematics in
  the ground frame (:func:`hand_ocp.kinematics.markers_to_angles`).
* **Paths**: ``PathPoint``, ``ConditionalPathPoint``, ``MovingPathPoint`` (one coordinate);
  ``WrapCylinder``, ``WrapSphere`` and ``WrapEllipsoid`` (any quadrant; ellipsoids'
  methods hybrid and midpoint), one or several per path, by OpenSim's rules.

Anything else is refused with a one-line :class:`OsimError` naming the element; with
``unsupported_wraps="drop"`` an unsupported wrap is left out instead (a warning, and the
report lists it). Non-muscle forces are not imported and are listed.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

from hand_ocp import coordinate_map, opensim_functions
from hand_ocp.musculotendon_paths import MusclePath, Point
from hand_ocp.opensim_ellipsoid import METHODS as ELLIPSOID_METHODS
from hand_ocp.opensim_ellipsoid import Ellipsoid
from hand_ocp.opensim_sphere import Sphere
from hand_ocp.opensim_wrapping import Cylinder, PathWrap, parse_quadrant
from hand_ocp.osim_xml import OsimError, axis_rotation, body_fixed_xyz, body_of, children, number, numbers, pose, text

MUSCLE_TYPES = ("Thelen2003Muscle", "Millard2012EquilibriumMuscle", "DeGrooteFregly2016Muscle", "Schutte1993Muscle", "Schutte1993Muscle_Deprecated")
#: What hand_ocp's rigid-tendon Hill model approximates, per OpenSim muscle type.
APPROXIMATED = {
    "Thelen2003Muscle": "Thelen's curves and compliant tendon",
    "Millard2012EquilibriumMuscle": "Millard's curves, compliant tendon and damping",
    "DeGrooteFregly2016Muscle": "De Groote-Fregly's curves and tendon",
    "Schutte1993Muscle": "Schutte's curves and tendon",
    "Schutte1993Muscle_Deprecated": "Schutte's curves and tendon",
}
NOT_YET = "not supported yet"


@dataclass(frozen=True)
class Imported:
    """What :func:`read` makes of a ``.osim`` file.

    Attributes
    ----------
    name : str
        The model's name.
    urdf_text : str
        Bodies and joints as URDF (link frames: see the module notes).
    paths : tuple of musculotendon_paths.MusclePath
        One per muscle, ``ForceSet`` order, with Hill parameters from the file.
    gravity : tuple of float
        m/s², ground frame.
    coordinates : tuple of str
        The generalised coordinates, ``CoordinateSet`` order.
    report : tuple of (str, str, str, str)
        (element type, name, ``mapped`` | ``approximated`` | ``dropped`` | ``not imported``,
        detail) for every element read.
    coordinate_map : hand_ocp.coordinate_map.CoordinateMap or None
        The tree's joint angles as functions of the coordinates, where they are not the
        coordinates themselves.
    markers : tuple of (str, str, numpy.ndarray)
        The ``MarkerSet``: (name, body, location in the body's link frame, m (3,)).
    """

    name: str
    urdf_text: str
    paths: tuple
    gravity: tuple
    coordinates: tuple
    report: tuple
    coordinate_map: object = None
    markers: tuple = ()


# -- small parsers ----------------------------------------------------------------------
def _spec(fn, where):
    """An OpenSim function element as a :func:`hand_ocp.opensim_functions.function_expr` spec."""
    if fn.tag == "Constant":
        return ("constant", number(fn, "value", where))
    if fn.tag == "LinearFunction":
        return ("linear", *(float(v) for v in numbers(fn, "coefficients", 2, where)))
    if fn.tag == "PolynomialFunction":
        node = fn.find("coefficients")
        return ("polynomial", tuple(float(v) for v in (node.text or "").split()) or (1.0,))
    if fn.tag == "SimmSpline":
        x, y = (np.array([float(v) for v in (fn.find(k).text or "").split()]) for k in ("x", "y"))
        if x.size < 2 or x.size != y.size or np.any(np.diff(x) <= 0) or not np.all(np.isfinite(np.r_[x, y])):
            raise OsimError(f"{where}: a SimmSpline needs at least 2 points with increasing, finite x")
        return ("spline", tuple(x), tuple(y))
    if fn.tag == "MultiplierFunction":
        inner = [c for c in children(fn, "function")]
        if not inner:
            raise OsimError(f"{where}: a MultiplierFunction without its function")
        return ("multiplier", number(fn, "scale", where, 1.0), _spec(inner[0], where))
    raise OsimError(f"{where}: function {fn.tag} {NOT_YET} (Constant, LinearFunction, PolynomialFunction, SimmSpline, MultiplierFunction are)")


def _function(axis_el, where):
    """The spec of a TransformAxis' function."""
    parts = [c for c in axis_el if c.tag not in ("coordinates", "axis")]
    if not parts:
        raise OsimError(f"{where}: no transform function")
    return _spec(parts[0], where)


# -- bodies and joints ------------------------------------------------------------------
def _frame(joint_el, socket, where):
    """(body, 4x4 pose of the frame in that body) of a joint's parent or child socket."""
    name = text(joint_el, socket)
    if not name:
        raise OsimError(f"{where}: missing <{socket}>")
    for f in children(joint_el, "frames"):
        if f.get("name") == name:
            if f.tag != "PhysicalOffsetFrame":
                raise OsimError(f"{where}: frame {name} is a {f.tag}, {NOT_YET}")
            body = body_of(text(f, "socket_parent"))
            R = body_fixed_xyz(numbers(f, "orientation", 3, where, [0, 0, 0]))
            return body, pose(R, numbers(f, "translation", 3, where, [0, 0, 0]))
    return body_of(name), np.eye(4)


def _coordinates(joint_el, where):
    out = []
    for c in children(joint_el, "coordinates"):
        name = c.get("name")
        lo, hi = numbers(c, "range", 2, f"{where} coordinate {name}", [-math.pi, math.pi])
        locked = text(c, "locked", "false").lower() == "true"
        out.append(dict(name=name, default=number(c, "default_value", where, 0.0), range=(lo, hi), locked=locked))
    return out


#: Joints as body-fixed axis sequences (kind, axis, coordinate index), q' = u, as Simbody's mobilizers (Planar: tx, ty along F, then rz).
_FIXED_AXES = {
    "PinJoint": [("revolute", (0.0, 0.0, 1.0), 0)],
    "SliderJoint": [("prismatic", (1.0, 0.0, 0.0), 0)],
    "UniversalJoint": [("revolute", (1.0, 0.0, 0.0), 0), ("revolute", (0.0, 1.0, 0.0), 1)],
    "GimbalJoint": [("revolute", (1.0, 0.0, 0.0), 0), ("revolute", (0.0, 1.0, 0.0), 1), ("revolute", (0.0, 0.0, 1.0), 2)],
    "PlanarJoint": [("prismatic", (1.0, 0.0, 0.0), 1), ("prismatic", (0.0, 1.0, 0.0), 2), ("revolute", (0.0, 0.0, 1.0), 0)],
}


def _motion(joint_el, kind, coords, where):
    """The joint's transform ``X_FM(q)`` as steps in order: ``("fixed", T)``, or ``("revolute" | "prismatic", axis, coordinate)``.

    A ``CustomJoint`` is ``X_FM = [R1(theta1) R2(theta2) R3(theta3), sum_i t_i e_i]``: the
    rotations compose in their order about their own (constant) axes, and the translations
    act along axes of F (checked against OpenSim 4.6, tests/test_osim.py). So the translations
    come first, then the rotations. Each axis' function must be ``Constant(c)`` or
    ``LinearFunction(1, b)`` of one coordinate (``b`` becomes a fixed offset).
    """
    if kind == "WeldJoint":
        return []
    if kind in _FIXED_AXES:
        axes = _FIXED_AXES[kind]
        if len(coords) != len(axes):
            raise OsimError(f"{where}: a {kind} has {len(axes)} coordinate(s), this one {len(coords)}")
        return [(moving, np.array(axis), coords[k]["name"], ("linear", 1.0, 0.0)) for moving, axis, k in axes]
    if kind != "CustomJoint":
        raise OsimError(f"{where}: {kind} {NOT_YET} ({', '.join(['WeldJoint', *_FIXED_AXES, 'CustomJoint'])} are)")
    axes = {ax.get("name"): ax for ax in children(joint_el, "SpatialTransform")}
    steps = []
    for name in ("translation1", "translation2", "translation3", "rotation1", "rotation2", "rotation3"):
        if name not in axes:
            continue
        ax, aw = axes[name], f"{where} {name}"
        spec = _function(ax, aw)
        axis = numbers(ax, "axis", 3, aw)
        if not np.linalg.norm(axis) > 0:
            raise OsimError(f"{aw}: the axis must not be zero")
        axis, moving = axis / np.linalg.norm(axis), "prismatic" if name.startswith("translation") else "revolute"
        if spec[0] == "constant":
            if spec[1] != 0.0:
                steps.append(("fixed", _offset(moving, axis, spec[1])))
            continue
        names = text(ax, "coordinates").split()
        if len(names) != 1:
            raise OsimError(f"{aw}: a function of {len(names)} coordinates {NOT_YET} (one is)")
        steps.append((moving, axis, names[0], spec))
    return steps


def _offset(moving, axis, value):
    """The fixed transform of a revolute (prismatic) axis held at ``value`` rad (m)."""
    return pose(np.eye(3), value * axis) if moving == "prismatic" else pose(axis_rotation(axis, value), np.zeros(3))


def _joints(model_el):
    joints = []
    for j in children(model_el, "JointSet/objects"):
        where = f"{j.tag} {j.get('name')}"
        coords = _coordinates(j, where)
        parent, X_parent = _frame(j, "socket_parent_frame", where)
        child, X_child = _frame(j, "socket_child_frame", where)
        motion = _motion(j, j.tag, coords, where)
        owned = {c["name"]: c for c in coords}
        for step in motion:
            if step[0] != "fixed" and step[2] not in owned:
                raise OsimError(f"{where}: its transform uses coordinate {step[2]}, which the joint does not own")
        # a locked coordinate holds its default value: a fixed step
        motion = [("fixed", _offset(st[0], st[1], float(opensim_functions.function_expr(st[3], ca.DM(owned[st[2]]["default"]))))) if st[0] != "fixed" and owned[st[2]]["locked"] else st
                  for st in motion]  # fmt: skip
        joints.append(dict(name=j.get("name"), type=j.tag, parent=parent, child=child, X_parent=X_parent, X_child=X_child, motion=motion, coordinates=coords))
    couplers = {}
    for c in children(model_el, "ConstraintSet/objects"):
        cw = f"{c.tag} {c.get('name')}"
        if c.tag != "CoordinateCouplerConstraint":
            raise OsimError(f"{cw}: constraints other than CoordinateCouplerConstraint are {NOT_YET}")
        if text(c, "isEnforced", "true").lower() == "false":
            continue
        independent, dependent = text(c, "independent_coordinate_names").split(), text(c, "dependent_coordinate_name")
        fn = [x for x in children(c, "coupled_coordinates_function")]
        if len(independent) != 1 or not dependent or not fn:
            raise OsimError(f"{cw}: one independent coordinate, a dependent one and a coupled_coordinates_function are needed ({NOT_YET} otherwise)")
        couplers[dependent] = (independent[0], ("multiplier", number(c, "scale_factor", cw, 1.0), _spec(fn[0], cw)))
    return joints, couplers


def _bodies(model_el):
    bodies = {}
    for b in children(model_el, "BodySet/objects"):
        where = f"Body {b.get('name')}"
        inertia = numbers(b, "inertia", 6, where, [0] * 6)
        Ixx, Iyy, Izz, Ixy, Ixz, Iyz = inertia
        bodies[b.get("name")] = dict(mass=number(b, "mass", where, 0.0), com=numbers(b, "mass_center", 3, where, [0, 0, 0]),
                                     inertia=np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]]),
                                     wraps=children(b, "WrapObjectSet/objects"))  # fmt: skip
    return bodies


def _f(x):
    return repr(float(x))


def _origin(T):
    rpy = pin.rpy.matrixToRpy(T[:3, :3])
    return f'<origin xyz="{" ".join(_f(x) for x in T[:3, 3])}" rpy="{" ".join(_f(x) for x in rpy)}"/>'


def _plan(joints, couplers):
    """Each joint's URDF ``chain`` (``("fixed", T)`` or ``(kind, axis, urdf joint, (lo, hi))``),
    the generalised coordinates, and a :class:`~hand_ocp.coordinate_map.CoordinateMap` when
    the tree's angles are not the coordinates themselves (None when they are)."""
    info = {c["name"]: c for j in joints for c in j["coordinates"]}
    for dep, (ind, _) in couplers.items():
        if dep not in info or ind not in info:
            raise OsimError(f"CoordinateCouplerConstraint: coordinate {dep if dep not in info else ind!r} is not in the model")
    names = tuple(c for c in info if not info[c]["locked"] and c not in couplers)
    steps = [st for j in joints for st in j["motion"] if st[0] != "fixed"]
    driven = [st[2] for st in steps]
    plain = (all(st[3][:2] == ("linear", 1.0) for st in steps) and len(set(driven)) == len(driven) and tuple(driven) == names)
    thetas = []
    for j in joints:
        j["chain"] = []
        for st in j["motion"]:
            if st[0] == "fixed":
                j["chain"].append(st)
            elif plain:
                j["chain"] += [("fixed", _offset(st[0], st[1], st[3][2]))] if st[3][2] else []
                j["chain"].append((st[0], st[1], st[2], info[st[2]]["range"]))
            else:
                j["chain"].append((st[0], st[1], f"{j['name']}_{st[2]}_{len(thetas)}", (-1e3, 1e3)))
                thetas.append(st)
    if plain:
        return names, None
    q = ca.SX.sym("q", len(names))

    def value(c, depth=0):
        if c in names:
            return q[names.index(c)]
        if c in couplers and depth < len(couplers):
            return opensim_functions.function_expr(couplers[c][1], value(couplers[c][0], depth + 1))
        if info[c]["locked"]:
            return ca.SX(info[c]["default"])
        raise OsimError(f"coordinate {c}: its couplers form a loop ({NOT_YET})")

    theta = ca.vertcat(*[opensim_functions.function_expr(st[3], value(st[2])) for st in thetas])
    lo, hi = np.array([info[c]["range"] for c in names]).reshape(-1, 2).T
    return names, coordinate_map.CoordinateMap(names, lo, hi, ca.Function("theta", [q], [theta], ["q"], ["theta"]))


def _joint_chain(j, origin):
    """URDF joints (and massless links between them) for one OpenSim joint's steps."""
    moving = [k for k, st in enumerate(j["chain"]) if st[0] != "fixed"]
    lines, parent, pending = [], j["parent"], origin
    for k, step in enumerate(j["chain"]):
        if step[0] == "fixed":
            pending = pending @ step[1]
            continue
        last = k == moving[-1] and all(st[0] == "fixed" and np.allclose(st[1], np.eye(4), atol=0) for st in j["chain"][k + 1 :])
        child = j["child"] if last else f"{j['name']}_{step[2]}"
        lo, hi = step[3]
        lines += [f'  <joint name="{step[2]}" type="{step[0]}">', f"    {_origin(pending)}", f'    <parent link="{parent}"/><child link="{child}"/>',
                  f'    <axis xyz="{" ".join(_f(x) for x in step[1])}"/><limit lower="{_f(lo)}" upper="{_f(hi)}" effort="0" velocity="0"/>', "  </joint>"]  # fmt: skip
        if not last:
            lines.append(f'  <link name="{child}"/>')
        parent, pending = child, np.eye(4)
    if parent != j["child"]:
        lines += [f'  <joint name="{j["name"]}" type="fixed">', f"    {_origin(pending)}", f'    <parent link="{parent}"/><child link="{j["child"]}"/>', "  </joint>"]
    return lines


def _urdf(name, bodies, joints, link_from_body):
    """URDF text: one link per body, in link frames ``link_from_body`` (4x4 per body)."""
    lines = [f'<robot name="{name}">', '  <link name="ground"/>']
    for b, data in bodies.items():
        if data["mass"] == 0 and not np.any(data["inertia"]):  # a massless body: a link without <inertial>
            lines.append(f'  <link name="{b}"/>')
            continue
        L = link_from_body[b]
        com, I = L[:3, :3] @ data["com"] + L[:3, 3], L[:3, :3] @ data["inertia"] @ L[:3, :3].T
        lines += [f'  <link name="{b}"><inertial><origin xyz="{" ".join(_f(x) for x in com)}" rpy="0 0 0"/>',
                  f'    <mass value="{_f(data["mass"])}"/><inertia ixx="{_f(I[0, 0])}" ixy="{_f(I[0, 1])}" ixz="{_f(I[0, 2])}" iyy="{_f(I[1, 1])}" iyz="{_f(I[1, 2])}" izz="{_f(I[2, 2])}"/>',
                  "  </inertial></link>"]  # fmt: skip
    for j in joints:
        lines += _joint_chain(j, link_from_body[j["parent"]] @ j["X_parent"])
    return "\n".join(lines + ["</robot>", ""])


# -- muscles ----------------------------------------------------------------------------
def _quadrant(value, where):
    """OpenSim's quadrant: None for ``all``, else ``(axis, sign)``."""
    try:
        return parse_quadrant(value)
    except ValueError as exc:
        raise OsimError(f"{where}: {exc}") from None


def _wrap_object(el, body, link_from_body, where):
    """A :class:`Cylinder` or :class:`Ellipsoid` in link coordinates, or the reason it is not supported."""
    if el.tag not in ("WrapCylinder", "WrapEllipsoid", "WrapSphere"):
        return f"{el.tag} {NOT_YET}"
    quadrant = _quadrant(text(el, "quadrant", "all"), where)
    L = link_from_body[body]
    R = L[:3, :3] @ body_fixed_xyz(numbers(el, "xyz_body_rotation", 3, where, [0, 0, 0]))
    t = L[:3, :3] @ numbers(el, "translation", 3, where, [0, 0, 0]) + L[:3, 3]
    if el.tag == "WrapSphere":  # OpenSim's sphere path is the great circle: the ellipsoid's, radii equal
        radius = number(el, "radius", where)
        if not radius > 0:
            raise OsimError(f"{where}: radius must be > 0 m, got {radius}")
        return Sphere(el.get("name"), body, R, t, radius, quadrant)
    if el.tag == "WrapEllipsoid":
        radii = numbers(el, "dimensions", 3, where)
        if not np.all(radii > 0):
            raise OsimError(f"{where}: dimensions must be > 0 m, got {radii}")
        return Ellipsoid(el.get("name"), body, R, t, radii, quadrant)
    radius, length = number(el, "radius", where), number(el, "length", where, 1.0)
    if not radius > 0 or not length > 0:
        raise OsimError(f"{where}: radius and length must be > 0 m, got {radius}, {length}")
    return Cylinder(el.get("name"), body, R, t, radius, length, quadrant)


#: OpenSim's ``Muscle`` defaults, which ``printToXML`` leaves out of a file (m, N, rad, l_m,o/s).
MUSCLE_DEFAULTS = {"max_isometric_force": 1000.0, "optimal_fiber_length": 0.1, "tendon_slack_length": 0.2, "pennation_angle": 0.0, "max_contraction_velocity": 10.0}


def _hill(m, where, source):
    def value(key, *tags):
        for tag in tags or (key,):
            if m.find(tag) is not None:
                return number(m, tag, where)
        return MUSCLE_DEFAULTS[key]  # OpenSim's default: the file omits default values

    hill = {key: value(key, *tags) for key, tags in (("max_isometric_force", ()), ("optimal_fiber_length", ()), ("tendon_slack_length", ()),
                                                     ("pennation_angle", ("pennation_angle_at_optimal", "pennation_angle")), ("max_contraction_velocity", ()))}  # fmt: skip
    hill["source"] = f"OpenSim {m.tag} in {source}"
    hill["passive_fiber_force"] = text(m, "ignore_passive_fiber_force", "false").lower() != "true"
    for key in ("max_isometric_force", "optimal_fiber_length", "tendon_slack_length"):
        if not hill[key] > 0:
            raise OsimError(f"{where}: {key} must be > 0, got {hill[key]}")
    return hill


def _moving_point(pp, body, L, coordinates, where):
    """A ``MovingPathPoint``: x, y, z functions of one coordinate (constants where absent)."""
    names, specs = set(), []
    for k, axis in enumerate("xyz"):
        fn = children(pp, f"{axis}_location")
        if not fn:
            specs.append(("constant", 0.0))
            continue
        specs.append(_spec(fn[0], f"{where} {axis}_location"))
        if specs[-1][0] != "constant":
            names.add(body_of(text(pp, f"socket_{axis}_coordinate") or text(pp, f"{axis}_coordinate")))
    if len(names) != 1:
        raise OsimError(f"{where}: its location must move with exactly one coordinate ({NOT_YET} for {len(names)})")
    (name,) = names
    if name not in coordinates or coordinates[name][0]:
        raise OsimError(f"{where}: its coordinate {name!r} is not a free coordinate of the model")
    return Point(body, L[:3, 3], name, functions=tuple(specs), rotation=L[:3, :3])


def _condition(pp, coordinates, where):
    """``(coordinate, lo, hi)`` of a ``ConditionalPathPoint``; ``True``/``False`` when its
    coordinate is locked (always on / never on at the default value)."""
    name = body_of(text(pp, "socket_coordinate") or text(pp, "coordinate"))
    if name not in coordinates:
        raise OsimError(f"{where}: its coordinate {name!r} is not a coordinate of the model")
    lo, hi = numbers(pp, "range", 2, where)
    locked, default = coordinates[name]
    if locked:
        return bool(lo - 1e-5 <= default <= hi + 1e-5)
    return name, float(lo), float(hi)


def _muscle(m, bodies, wrap_objects, link_from_body, unsupported_wraps, source, report, coordinates):
    where = f"{m.tag} {m.get('name')}"
    points = []
    for pp in children(m, "GeometryPath/PathPointSet/objects"):
        if pp.tag not in ("PathPoint", "ConditionalPathPoint", "MovingPathPoint"):
            raise OsimError(f"{where}: {pp.tag} {pp.get('name')} {NOT_YET} (PathPoint, ConditionalPathPoint and MovingPathPoint are)")
        body = body_of(text(pp, "socket_parent_frame") or text(pp, "body"))
        if body not in link_from_body:
            raise OsimError(f"{where}: path point {pp.get('name')} is on {body!r}, which is not a body of the model ({NOT_YET} for offset frames)")
        L = link_from_body[body]
        if pp.tag == "MovingPathPoint":
            points.append(_moving_point(pp, body, L, coordinates, f"{where} MovingPathPoint {pp.get('name')}"))
            continue
        active = _condition(pp, coordinates, f"{where} {pp.tag} {pp.get('name')}") if pp.tag == "ConditionalPathPoint" else None
        if active is not False:
            points.append(Point(body, L[:3, :3] @ numbers(pp, "location", 3, where) + L[:3, 3], active=active or None))
    if len(points) < 2:
        raise OsimError(f"{where}: a path needs at least 2 path points, got {len(points)}")
    wraps = []
    for pw in children(m, "GeometryPath/PathWrapSet/objects"):
        name = text(pw, "wrap_object")
        if name not in wrap_objects:
            raise OsimError(f"{where}: PathWrap {pw.get('name')} names wrap object {name!r}, which no body has")
        el, body = wrap_objects[name]
        if text(el, "active", "true").lower() == "false":
            report.append(("PathWrap", f"{m.get('name')}/{name}", "mapped", "inactive wrap object: ignored, as OpenSim does"))
            continue
        cyl, method = _wrap_object(el, body, link_from_body, f"{el.tag} {name}"), text(pw, "method", "hybrid").lower()
        if isinstance(cyl, Ellipsoid):  # the method is the PathWrap's; axial reuses the previous evaluation's points
            cyl = dataclasses.replace(cyl, method=method) if method in ELLIPSOID_METHODS else f"with PathWrap method {method!r} {NOT_YET} (hybrid and midpoint are)"
        if isinstance(cyl, str):
            if unsupported_wraps != "drop":
                raise OsimError(f"{where}: wrap object {name}: {cyl}; Hand.from_osim(..., unsupported_wraps='drop') leaves it out")
            report.append(("PathWrap", f"{m.get('name')}/{name}", "dropped", f"{cyl}: the path is straight where OpenSim wraps it"))
            continue
        if any(p.active for p in points):
            raise OsimError(f"{where}: wrap object {name} on a path with a ConditionalPathPoint {NOT_YET}")
        lo, hi = (int(x) for x in numbers(pw, "range", 2, where, [-1, -1]))
        start, end = (lo - 1 if lo >= 1 else 0), (hi - 1 if hi >= 1 else len(points) - 1)
        if not 0 <= start < end < len(points):
            raise OsimError(f"{where}: PathWrap {pw.get('name')} range {lo} {hi} is outside its {len(points)} points")
        wraps.append(PathWrap(cyl, start, end))
        how = f"{method} plane, 1 mm chords; exact tangent points where OpenSim's search stops within about 1e-6 m" if el.tag == "WrapEllipsoid" else "OpenSim's rules"
        report.append(("PathWrap", f"{m.get('name')}/{name}", "mapped", f"{el.tag} over points {start + 1}-{end + 1}, {how}"))
    if len(wraps) > 1:
        report.append(("PathWrapSet", m.get("name"), "mapped", f"{len(wraps)} wrap objects: OpenSim's rounds (up to 8, to 0.5 mm), its cached tangent-point locations included"))
    hill = _hill(m, where, source)
    report.append((m.tag, m.get("name"), "approximated", f"rigid-tendon Hill model of thesis §3.2.2 with pennation {hill['pennation_angle']:.3f} rad "
                   f"(constant thickness) in place of {APPROXIMATED[m.tag]}; max contraction velocity {hill['max_contraction_velocity']:g} l_m,o/s recorded, not used"))  # fmt: skip
    return MusclePath(m.get("name"), m.get("name"), None, tuple(points), hill=hill, wraps=tuple(wraps))


# -- the model --------------------------------------------------------------------------
def _markers(model, link_from_body, report):
    """The ``MarkerSet``: (name, body, location in its link frame) per marker, file order."""
    out = []
    for mk in children(model, "MarkerSet/objects"):
        where = f"{mk.tag} {mk.get('name')}"
        if mk.tag != "Marker":
            raise OsimError(f"{where}: only Marker is read in a MarkerSet")
        body = body_of(text(mk, "socket_parent_frame") or text(mk, "body"))
        if body not in link_from_body:
            raise OsimError(f"{where}: it is on {body!r}, which is not a body of the model ({NOT_YET} for offset frames)")
        if any(name == mk.get("name") for name, _, _ in out):
            raise OsimError(f"{where}: two markers have this name")
        L = link_from_body[body]
        out.append((mk.get("name"), body, L[:3, :3] @ numbers(mk, "location", 3, where) + L[:3, 3]))
        report.append(("Marker", mk.get("name"), "mapped", f"on {body} (for marker IK: Hand.from_osim, hand-ocp kinematics --osim)"))
    return tuple(out)


def _parse(path):
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except OSError as exc:
        raise OsimError(f"cannot read {path}: {exc.strerror}") from exc
    except ET.ParseError as exc:
        raise OsimError(f"{path.name} is not well-formed XML: {exc}") from exc
    model = root.find("Model") if root.tag == "OpenSimDocument" else None
    if model is None:
        raise OsimError(f"{path.name} is not an OpenSim model (no <OpenSimDocument><Model>)")
    return path, model


def read(path, unsupported_wraps="error"):
    """Read an OpenSim ``.osim`` model (format 4.x); see the module notes for what is supported.

    Parameters
    ----------
    path : str or pathlib.Path
    unsupported_wraps : {"error", "drop"}
        What to do with a wrap object hand_ocp cannot compute yet.

    Returns
    -------
    Imported
    """
    if unsupported_wraps not in ("error", "drop"):
        raise ValueError(f"unsupported_wraps must be 'error' or 'drop', got {unsupported_wraps!r}")
    path, model = _parse(path)
    gravity = tuple(float(g) for g in numbers(model, "gravity", 3, "Model", [0, -9.80665, 0]))
    bodies, (joints, couplers) = _bodies(model), _joints(model)
    coords, cmap = _plan(joints, couplers)
    link_from_body = {"ground": np.eye(4)}
    report = []
    for j in joints:
        if j["child"] in link_from_body or j["child"] not in bodies:
            raise OsimError(f"{j['type']} {j['name']}: child {j['child']!r} is ground, unknown or already has a parent joint (closed loops are {NOT_YET})")
        X = j["X_child"]
        link_from_body[j["child"]] = pose(X[:3, :3].T, -X[:3, :3].T @ X[:3, 3])
        steps = [f"{st[0]} {st[2]} about {np.round(st[1], 6).tolist()}" for st in j["motion"] if st[0] != "fixed"]
        report.append((j["type"], j["name"], "mapped", "; ".join(steps) or "fixed"))
    missing = [b for b in bodies if b not in link_from_body]
    if missing:
        raise OsimError(f"Body {missing[0]}: no joint connects it to the model")
    unordered = [j for j in joints if j["parent"] not in link_from_body]
    if unordered:
        raise OsimError(f"{unordered[0]['type']} {unordered[0]['name']}: parent {unordered[0]['parent']!r} is not a body of the model")
    wrap_objects = {el.get("name"): (el, b) for b, data in bodies.items() for el in data["wraps"]}
    coordinate_info = {c["name"]: (c["locked"], c["default"]) for j in joints for c in j["coordinates"]}
    paths = []
    for f in children(model, "ForceSet/objects"):
        if f.tag in MUSCLE_TYPES:
            paths.append(_muscle(f, bodies, wrap_objects, link_from_body, unsupported_wraps, path.name, report, coordinate_info))
        else:
            report.append((f.tag, f.get("name"), "not imported", "not a muscle"))
    dropped = [r[1] for r in report if r[2] == "dropped"]
    if dropped:
        warnings.warn(f"{path.name}: wrap objects left out ({', '.join(dropped)}); those paths are straight where OpenSim wraps them", stacklevel=2)
    urdf_text = _urdf(model.get("name") or path.stem, bodies, joints, link_from_body)
    if cmap is not None:  # theta in the order Pinocchio reads the tree's joints
        order = [n for n in pin.buildModelFromXML(urdf_text).names[1:]]
        emitted = [st[2] for j in joints for st in j["chain"] if st[0] != "fixed"]
        q = ca.SX.sym("q", len(coords))
        theta = cmap.theta(q)[[emitted.index(n) for n in order]]
        cmap = coordinate_map.CoordinateMap(cmap.names, cmap.lower, cmap.upper, ca.Function("theta", [q], [theta], ["q"], ["theta"]))
        report.append(("CoordinateSet", "", "mapped", f"{len(order)} joint angles as functions of {len(coords)} coordinates (splines, scales, couplers)"))
    markers = _markers(model, link_from_body, report)
    return Imported(model.get("name") or path.stem, urdf_text, tuple(paths), gravity, coords, tuple(report), cmap, markers)
