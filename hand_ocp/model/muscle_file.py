"""Reading and writing muscle files (TOML), format ``hand_ocp.muscles`` version 1.

A muscle file holds the geometry of every musculotendon path, in SI units::

    format = "hand_ocp.muscles"
    version = 1

    [reference_lengths]          # optional: m, per link, for "scaled" coordinates
    index_proximal = 0.0441

    [[paths]]
    name = "FDP2"                # unique path name
    muscle = "FDP"               # the muscle the path belongs to
    role = "flexor"              # flexor | extensor | intrinsic
    points = [                   # ordered bounding points, origin to insertion
      { body = "hand_base", position = [-0.016, 0.008, -0.012] },   # m, in the link frame
      { body = "index_proximal", scaled = [0.1, 0.15, 0.0] },       # x reference length
      { body = "index_proximal", scaled = [0.2, 0.0, -0.2],         # a moving point: its
        moving = { joint = "index_pip_flex",                         # position plus c_k theta^k,
                   scaled = [[-0.1, 0.0, 0.0], [0.0, 0.0, -0.05]] } },  # k = 1, 2 (MovingPathPoint)
    ]
    [[paths.obstacles]]          # optional, one per wrapped segment
    segment = 1                  # wraps the segment points[1] -> points[2]
    body = "index_metacarpal"    # must be the link of points[1] or points[2]
    centre = [0.0646, 0.0, 0.0]  # or centre_scaled; m, a point of the axis
    axis = [0.0, 1.0, 0.0]       # axis direction in the link frame
    radius = 0.008               # or radius_scaled; m, signed: wrapping sense (Eqs 3.4-3.5)
    [paths.hill]                 # optional Hill parameters (models 4-5)
    pcsa = 1.77e-4               # m², F_max = max_stress * pcsa (Eq 3.22)
    optimal_fiber_length = 0.075 # m
    source = "Lieber et al. 1992; Holzbaur et al. 2005"

with a top-level ``max_stress`` (N/m², the S of Eq 3.22) when any path has Hill parameters.

``scaled`` coordinates are multiplied by the link's reference length (the bone length for
the hand's bones, the third-metacarpal length for ``hand_base``, the thumb-metacarpal length
for ``thumb_base``), so one file serves any hand length. Points on links the model does not
have (the forearm and humerus points of extrinsic muscles in the 26-DoF hand) are skipped:
the path then starts at its first point on a link of the model.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hand_ocp.io.atomic import write_text
from hand_ocp.musculotendon_paths import MAX_MOVING_DEGREE, MusclePath, Obstacle, Point, points_inside_obstacles
from hand_ocp.opensim_ellipsoid import METHODS as ELLIPSOID_METHODS
from hand_ocp.opensim_ellipsoid import Ellipsoid
from hand_ocp.opensim_sphere import Sphere
from hand_ocp.opensim_wrapping import Cylinder, PathWrap, parse_quadrant, quadrant_name

FORMAT = "hand_ocp.muscles"
VERSION = 1
#: Versions this hand_ocp reads: 1, and 2 (docs/muscle_file.md: gravity and passive torques in
#: the file, ``role`` optional, ``max_isometric_force``, slack, pennation and maximum contraction
#: velocity as data, Hill parameters optional for ``model="ideal"``).
VERSIONS = (1, 2)
ROLES = ("flexor", "extensor", "intrinsic")
MIRROR = np.diag([1.0, -1.0, 1.0])
#: m: a bounding point farther than this from its link's origin is an error (a humerus is ~0.3 m).
MAX_POINT_DISTANCE = 1.0


class MuscleFileError(ValueError):
    """A malformed muscle file; the message names the path and the field."""


def _vector(value, where, n=3):
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise MuscleFileError(f"{where}: expected a list of {n} numbers, got {value!r}")
    try:
        arr = np.array([float(v) for v in value])
    except (TypeError, ValueError):
        raise MuscleFileError(f"{where}: expected numbers, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise MuscleFileError(f"{where}: non-finite number in {value!r}")
    return arr


def _scalar(value, where):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise MuscleFileError(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise MuscleFileError(f"{where}: non-finite number {value!r}")
    return x


def _require(table, key, where):
    if key not in table:
        raise MuscleFileError(f"{where}: missing key '{key}'")
    return table[key]


def _length_of(body, reference_lengths, where):
    if body not in reference_lengths:
        raise MuscleFileError(f"{where}: scaled coordinates on link '{body}' need a reference length for it ([reference_lengths])")
    return reference_lengths[body]


def parse(data, bodies, reference_lengths=None, side="right", source="muscle file", on_chain=None):
    """Validate a parsed muscle file and build its paths.

    Parameters
    ----------
    data : dict
        The parsed TOML.
    bodies : collection of str
        Link names of the model; points on other links are skipped when ``skip`` allows,
        i.e. for links listed in ``data["optional_bodies"]``; any other unknown link is an error.
    reference_lengths : dict of str -> float, optional
        m; overridden per link by the file's ``[reference_lengths]``.
    on_chain : callable, optional
        ``on_chain(link, a, b)``: whether ``link`` lies on the kinematic chain joining links
        ``a`` and ``b`` (inclusive). An obstacle must sit on the chain of its segment. Without
        it, an obstacle must be on one of the segment's two links.
    side : {"right", "left"}
        A left model mirrors every point, centre and axis through the x-z plane of its link
        and flips the wrapping sense (the URDF of a left hand is mirrored the same way).

    Returns
    -------
    list of MusclePath
    """
    if data.get("format") != FORMAT:
        raise MuscleFileError(f"{source}: 'format' must be \"{FORMAT}\", got {data.get('format')!r}")
    if data.get("version") not in VERSIONS:
        raise MuscleFileError(f"{source}: unsupported 'version' {data.get('version')!r} (this hand_ocp reads {', '.join(map(str, VERSIONS))})")
    v2 = data["version"] == 2
    lengths = dict(reference_lengths or {})
    for body, value in data.get("reference_lengths", {}).items():
        lengths[body] = _scalar(value, f"{source}: reference_lengths.{body}")
    optional = frozenset(data.get("optional_bodies", []))
    bodies = frozenset(bodies)
    raw_paths = _require(data, "paths", source)
    if not isinstance(raw_paths, list) or not raw_paths:
        raise MuscleFileError(f"{source}: 'paths' must be a non-empty array of tables")
    ctx = _Context(source, bodies, optional, lengths, MIRROR if side == "left" else np.eye(3), -1.0 if side == "left" else 1.0, on_chain)
    out, seen = [], set()
    for k, raw in enumerate(raw_paths):
        name = raw.get("name", f"#{k}")
        where = f"{source}: path '{name}'"
        name = _require(raw, "name", where)
        if name in seen:
            raise MuscleFileError(f"{where}: duplicate path name")
        seen.add(name)
        muscle = _require(raw, "muscle", where)
        role = raw.get("role") if v2 else _require(raw, "role", where)
        if role not in ROLES and not (v2 and role is None):
            raise MuscleFileError(f"{where}, field 'role': must be one of {ROLES}, got {role!r}")
        raw_points = _require(raw, "points", where)
        if not isinstance(raw_points, list):
            raise MuscleFileError(f"{where}, field 'points': must be an array")
        points, index_map = _parse_points(ctx, raw_points, where)
        obstacles = _parse_obstacles(ctx, raw.get("obstacles", []), raw_points, index_map, where)
        hill = (_parse_hill_v2 if v2 else _parse_hill)(data, raw["hill"], f"{where}, hill", name, source) if "hill" in raw else None
        if not v2 and any(p.active for p in points):
            raise MuscleFileError(f"{where}: 'active' points need version 2")
        wraps = ()
        if "opensim_wrap" in raw:
            if not v2 or obstacles or any(p.active for p in points) or len(points) != len(raw_points):
                raise MuscleFileError(f"{where}: an opensim_wrap needs version 2, no obstacles, no active points and every point on the model")
            tables = raw["opensim_wrap"] if isinstance(raw["opensim_wrap"], list) else [raw["opensim_wrap"]]
            wraps = tuple(_parse_opensim_wrap(ctx, t, len(points), f"{where}, opensim_wrap {k}" if len(tables) > 1 else where) for k, t in enumerate(tables))
        out.append(MusclePath(name, muscle, role, points, obstacles, hill, wraps))
    return out


@dataclass(frozen=True)
class _Context:
    """What every path of one file is parsed against."""

    source: str
    bodies: frozenset
    optional: frozenset
    lengths: dict
    flip: np.ndarray
    sense: float
    on_chain: object


def _parse_points(ctx, raw_points, where):
    """``(points, {file index: model index})``: points on links the model lacks are skipped."""
    points, index_map = [], {}
    for i, rp in enumerate(raw_points):
        pw = f"{where}, points[{i}]"
        body = _require(rp, "body", pw)
        if body not in ctx.bodies:
            if body in ctx.optional:
                continue
            raise MuscleFileError(f"{pw}, field 'body': unknown link '{body}'")
        if ("position" in rp) == ("scaled" in rp):
            raise MuscleFileError(f"{pw}: give exactly one of 'position' (m) or 'scaled'")
        if "position" in rp:
            pos = _vector(rp["position"], f"{pw}, field 'position'")
        else:
            pos = _vector(rp["scaled"], f"{pw}, field 'scaled'") * _length_of(body, ctx.lengths, pw)
        if np.linalg.norm(pos) > MAX_POINT_DISTANCE:
            raise MuscleFileError(f"{pw}: the point is {np.linalg.norm(pos):.3g} m from the origin of '{body}'; "
                                  f"no bounding point of a hand or arm lies more than {MAX_POINT_DISTANCE:g} m from its link (units?)")  # fmt: skip
        active = _parse_active(rp["active"], pw) if "active" in rp else None
        index_map[i] = len(points)
        if isinstance(rp.get("moving"), dict) and "functions" in rp["moving"]:
            points.append(_parse_function_point(ctx, rp, body, pos, pw))
            continue
        coordinate, coefficients = _parse_moving(ctx, rp.get("moving"), body, pw)
        points.append(Point(body, ctx.flip @ pos, coordinate, [ctx.flip @ row for row in coefficients], active))
    if len(points) < 2:
        raise MuscleFileError(f"{where}, field 'points': needs at least 2 points on links of this model, has {len(points)}")
    return points, index_map


def _spec(raw, where):
    """An OpenSim function written as an array: ``["constant", c]``, ``["linear", k, b]``,
    ``["polynomial", [c_n, ..., c_0]]``, ``["spline", [x...], [y...]]``, ``["multiplier", s, function]``."""
    if not isinstance(raw, list) or not raw or raw[0] not in ("constant", "linear", "polynomial", "spline", "multiplier"):
        raise MuscleFileError(f"{where}: a function is [\"constant\", c], [\"linear\", k, b], [\"polynomial\", [...]], [\"spline\", [x], [y]] or [\"multiplier\", s, f]")
    kind, args = raw[0], raw[1:]
    try:
        if kind == "multiplier":
            return ("multiplier", float(args[0]), _spec(args[1], where))
        if kind in ("polynomial", "spline"):
            arrays = tuple(tuple(float(v) for v in a) for a in args)
            if kind == "spline" and (len(arrays) != 2 or len(arrays[0]) < 2 or len(arrays[0]) != len(arrays[1]) or np.any(np.diff(arrays[0]) <= 0)):
                raise ValueError
            return (kind, *arrays)
        return (kind, *(float(v) for v in args))
    except (TypeError, ValueError, IndexError):
        raise MuscleFileError(f"{where}: malformed {kind} function {raw!r}") from None


def _parse_function_point(ctx, rp, body, pos, where):
    """A point whose place in its OpenSim body is x, y, z functions of one joint (MovingPathPoint)."""
    mw = f"{where}, field 'moving'"
    if ctx.sense < 0:
        raise MuscleFileError(f"{mw}: function-driven points on a mirrored (left) model are not supported yet")
    mv = rp["moving"]
    joint, functions = _require(mv, "joint", mw), _require(mv, "functions", mw)
    if not isinstance(functions, list) or len(functions) != 3:
        raise MuscleFileError(f"{mw}, field 'functions': three functions, of x, y and z")
    R = np.array([_vector(row, f"{mw}, field 'rotation'") for row in mv.get("rotation", np.eye(3).tolist())])
    return Point(body, pos, joint, functions=tuple(_spec(f, f"{mw}, functions[{k}]") for k, f in enumerate(functions)), rotation=R)


def _parse_active(raw, where):
    """``(joint, lo, hi)`` of a point on the path only within a joint range (version 2)."""
    aw = f"{where}, field 'active'"
    if not isinstance(raw, dict) or not isinstance(raw.get("joint"), str):
        raise MuscleFileError(f"{aw}: must be a table {{ joint = ..., range = [lo, hi] }} (rad)")
    lo, hi = _vector(_require(raw, "range", aw), f"{aw}, field 'range'", 2)
    if not lo <= hi:
        raise MuscleFileError(f"{aw}, field 'range': lo must not exceed hi, got [{lo}, {hi}]")
    return raw["joint"], float(lo), float(hi)


def _parse_opensim_wrap(ctx, raw, n_points, where):
    """A version-2 ``[paths.opensim_wrap]``: an OpenSim cylinder or ellipsoid by OpenSim's rules."""
    ww = f"{where}, opensim_wrap"
    if ctx.sense < 0:
        raise MuscleFileError(f"{ww}: OpenSim wrap objects on a mirrored (left) model are not supported yet")
    kind, body = _require(raw, "type", ww), _require(raw, "body", ww)
    if body not in ctx.bodies:
        raise MuscleFileError(f"{ww}, field 'body': unknown link '{body}'")
    R = np.array([_vector(row, f"{ww}, field 'rotation'") for row in _require(raw, "rotation", ww)])
    if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
        raise MuscleFileError(f"{ww}, field 'rotation': must be a 3x3 rotation matrix (link <- wrap frame)")
    t = _vector(_require(raw, "translation", ww), f"{ww}, field 'translation'")
    try:
        quadrant = parse_quadrant(raw.get("quadrant", "all"))
    except ValueError as exc:
        raise MuscleFileError(f"{ww}, field 'quadrant': {exc}") from None
    start, end = _require(raw, "points", ww)
    if not (isinstance(start, int) and isinstance(end, int) and 0 <= start < end < n_points):
        raise MuscleFileError(f"{ww}, field 'points': [first, last] 0-based point indices of the path, got {[start, end]}")
    name = str(raw.get("name", ""))
    if kind == "cylinder":
        radius, length = (_scalar(_require(raw, k, ww), f"{ww}, field '{k}'") for k in ("radius", "length"))
        if not (radius > 0 and length > 0):
            raise MuscleFileError(f"{ww}: radius and length must be positive (m)")
        return PathWrap(Cylinder(name, body, R, t, radius, length, quadrant), start, end)
    if kind == "ellipsoid":
        radii = _vector(_require(raw, "radii", ww), f"{ww}, field 'radii'")
        if not np.all(radii > 0):
            raise MuscleFileError(f"{ww}, field 'radii': must be positive (m)")
        method = raw.get("method", "hybrid")
        if method not in ELLIPSOID_METHODS:
            raise MuscleFileError(f"{ww}, field 'method': one of {', '.join(ELLIPSOID_METHODS)}, got {method!r}")
        return PathWrap(Ellipsoid(name, body, R, t, radii, quadrant, method), start, end)
    if kind == "sphere":
        radius = _scalar(_require(raw, "radius", ww), f"{ww}, field 'radius'")
        if not radius > 0:
            raise MuscleFileError(f"{ww}: a sphere needs a positive radius (m)")
        return PathWrap(Sphere(name, body, R, t, radius, quadrant), start, end)
    raise MuscleFileError(f"{ww}, field 'type': 'cylinder', 'ellipsoid' or 'sphere', got {kind!r}")


def _parse_moving(ctx, raw, body, where):
    """``(joint, coefficient rows)`` of a moving point's ``moving`` table, or ``(None, [])``."""
    if raw is None:
        return None, []
    mw = f"{where}, field 'moving'"
    if not isinstance(raw, dict):
        raise MuscleFileError(f"{mw}: must be a table {{ joint = ..., position = [[...], ...] }} or with 'scaled'")
    joint = _require(raw, "joint", mw)
    if not isinstance(joint, str):
        raise MuscleFileError(f"{mw}, field 'joint': must be a joint name, got {joint!r}")
    if ("position" in raw) == ("scaled" in raw):
        raise MuscleFileError(f"{mw}: give exactly one of 'position' (m/rad^k) or 'scaled' (x the link's reference length)")
    key = "position" if "position" in raw else "scaled"
    rows = raw[key]
    if not isinstance(rows, list) or not 1 <= len(rows) <= MAX_MOVING_DEGREE:
        raise MuscleFileError(f"{mw}, field '{key}': must be 1 to {MAX_MOVING_DEGREE} rows [x, y, z], the coefficients of theta^1, theta^2, ...")
    scale = 1.0 if key == "position" else _length_of(body, ctx.lengths, mw)
    return joint, [_vector(row, f"{mw}, field '{key}'[{k}]") * scale for k, row in enumerate(rows)]


def _parse_obstacles(ctx, raw_obstacles, raw_points, index_map, where):
    """``{model segment index: Obstacle}``; obstacles of skipped segments are dropped."""
    obstacles = {}
    for j, ro in enumerate(raw_obstacles):
        ow = f"{where}, obstacles[{j}]"
        segment = _require(ro, "segment", ow)
        if not isinstance(segment, int) or not 0 <= segment < len(raw_points) - 1:
            raise MuscleFileError(f"{ow}, field 'segment': must be an integer in [0, {len(raw_points) - 2}], got {segment!r}")
        if segment not in index_map or segment + 1 not in index_map:
            continue  # a segment on links this model does not have
        body = _require(ro, "body", ow)
        ends = (raw_points[segment]["body"], raw_points[segment + 1]["body"])
        touches = body in ends if ctx.on_chain is None else (body in ctx.bodies and ctx.on_chain(body, *ends))
        if not touches:
            raise MuscleFileError(f"{ow}, field 'body': the obstacle is on '{body}', which segment {segment} (joining {ends[0]!r} and {ends[1]!r}) does not touch")
        centre = _scaled_value(ctx, ro, "centre", body, ow, _vector)
        radius = _scaled_value(ctx, ro, "radius", body, ow, _scalar)
        axis = _vector(_require(ro, "axis", ow), f"{ow}, field 'axis'")
        if np.linalg.norm(axis) < 1e-12:
            raise MuscleFileError(f"{ow}, field 'axis': must not be zero")
        if radius == 0:
            raise MuscleFileError(f"{ow}, field 'radius': must not be zero")
        obstacles[index_map[segment]] = Obstacle(body, ctx.flip @ centre, ctx.flip @ (axis / np.linalg.norm(axis)), ctx.sense * radius)
    return obstacles


def _scaled_value(ctx, table, key, body, where, read):
    """``table[key]`` (m) or ``table[key + "_scaled"]`` x the link's reference length."""
    if (key in table) == (f"{key}_scaled" in table):
        raise MuscleFileError(f"{where}: give exactly one of '{key}' (m) or '{key}_scaled'")
    if key in table:
        return read(table[key], f"{where}, field '{key}'")
    return read(table[f"{key}_scaled"], f"{where}, field '{key}_scaled'") * _length_of(body, ctx.lengths, where)


def _parse_hill(data, rh, hw, name, source):
    """Hill parameters of one path: PCSA, l_m,o and F_max = max_stress x PCSA (Eq 3.22)."""
    stress = _scalar(_require(data, "max_stress", f"{source} (needed by the hill table of path '{name}')"), f"{source}: max_stress")
    pcsa = _scalar(_require(rh, "pcsa", hw), f"{hw}, field 'pcsa'")
    l_mo = _scalar(_require(rh, "optimal_fiber_length", hw), f"{hw}, field 'optimal_fiber_length'")
    for key, value in (("pcsa", pcsa), ("optimal_fiber_length", l_mo)):
        if value <= 0:
            raise MuscleFileError(f"{hw}, field '{key}': must be positive, got {value}")
    if stress <= 0:
        raise MuscleFileError(f"{source}: max_stress must be positive, got {stress}")
    return {"pcsa": pcsa, "optimal_fiber_length": l_mo, "max_isometric_force": stress * pcsa, "source": str(rh.get("source", ""))}


#: Optional numbers of a version-2 ``[paths.hill]`` table, with their ranges.
HILL_V2 = {"optimal_fiber_length": (0.0, None), "tendon_slack_length": (0.0, None), "pennation_angle": (0.0, math.pi / 2), "max_contraction_velocity": (0.0, None)}


def _parse_hill_v2(data, rh, hw, name, source):
    """Version 2: ``max_isometric_force`` (N) or ``pcsa`` with ``max_stress``; the rest optional."""
    if ("max_isometric_force" in rh) == ("pcsa" in rh):
        raise MuscleFileError(f"{hw}: give exactly one of 'max_isometric_force' (N) or 'pcsa' (m², with a top-level max_stress)")
    key = "pcsa" if "pcsa" in rh else "max_isometric_force"
    value = _scalar(rh[key], f"{hw}, field '{key}'")
    if value <= 0:
        raise MuscleFileError(f"{hw}, field '{key}': must be positive, got {value}")
    hill = {"max_isometric_force": value, "source": str(rh.get("source", ""))}
    if key == "pcsa":  # F_max = S PCSA (Eq 3.22)
        stress = _scalar(_require(data, "max_stress", f"{source} (needed by the pcsa of path '{name}')"), f"{source}: max_stress")
        if stress <= 0:
            raise MuscleFileError(f"{source}: max_stress must be positive, got {stress}")
        hill.update(pcsa=value, max_isometric_force=stress * value)
    hill["optimal_fiber_length"] = math.nan  # model="ideal" needs none of these
    for key, (lo, hi) in HILL_V2.items():
        if key in rh:
            value = _scalar(rh[key], f"{hw}, field '{key}'")
            if not (value > lo or (key == "pennation_angle" and value == 0)) or (hi is not None and value >= hi):
                raise MuscleFileError(f"{hw}, field '{key}': must be in {'[' if key == 'pennation_angle' else '('}{lo}, {hi if hi is not None else 'inf'}), got {value}")
            hill[key] = value
    if "passive_fiber_force" in rh:
        if not isinstance(rh["passive_fiber_force"], bool):
            raise MuscleFileError(f"{hw}, field 'passive_fiber_force': must be true or false, got {rh['passive_fiber_force']!r}")
        hill["passive_fiber_force"] = rh["passive_fiber_force"]
    unknown = sorted(set(rh) - set(HILL_V2) - {"max_isometric_force", "pcsa", "source", "passive_fiber_force"})
    if unknown:
        raise MuscleFileError(f"{hw}: unknown field(s) {', '.join(unknown)}")
    return hill


def model_defaults(path, gravity, passive, default_gravity):
    """``(gravity, passive)`` for a model built with muscle file ``path``: the arguments where
    given (not None), else a version-2 file's ``gravity`` (m/s²) and ``passive``
    (``"thesis"``, ``"none"`` or a passive-parameter file, relative to the muscle file), else
    ``default_gravity`` and, by version, ``"thesis"`` (1: by joint name, as before) or ``"none"`` (2)."""
    data = {}
    if path is not None and (gravity is None or passive is None):
        try:
            with open(path, "rb") as handle:
                data = tomllib.load(handle)
        except (OSError, tomllib.TOMLDecodeError):
            data = {}  # load() reports what is wrong with the file
    v2 = data.get("version") == 2
    if gravity is None:
        gravity = _vector(data["gravity"], f"{Path(path).name}: gravity") if v2 and "gravity" in data else default_gravity
    if passive is None:
        passive = data.get("passive", "none") if v2 else "thesis"
        if passive not in ("thesis", "none"):
            passive = str(Path(path).parent / passive)
    return gravity, passive


def load(path, bodies, reference_lengths=None, side="right", on_chain=None, rest_placements=None):
    """Read and validate a muscle file (see :func:`parse`).

    ``rest_placements`` (numeric link placements at the rest posture, see
    :func:`hand_ocp.musculotendon_paths.numeric_placements`) adds one more check: no bounding
    point may lie inside its segment's cylinder there.
    """
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
    except OSError as exc:
        raise MuscleFileError(f"cannot read muscle file {path}: {exc.strerror}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise MuscleFileError(f"{path}: not valid TOML: {exc}") from exc
    paths = parse(data, bodies, reference_lengths, side, source=str(path.name), on_chain=on_chain)
    for p in paths if rest_placements is not None else ():
        for n, i, rho, radius in points_inside_obstacles(p, rest_placements):
            raise MuscleFileError(
                f"{path.name}: path '{p.name}', obstacle of segment {n} (on '{p.obstacles[n].body}'): bounding point {i} "
                f"(on '{p.points[i].body}') lies inside the cylinder at the rest posture ({rho * 1e3:.2f} mm from its axis, radius {radius * 1e3:.2f} mm)"
            )
    return paths


def _fmt(values):
    return "[" + ", ".join(repr(round(float(v), 12)) for v in values) + "]"


def dumps(paths, header="", reference_lengths=None, optional_bodies=(), max_stress=None):
    """TOML text of a list of path dictionaries (the inverse of :func:`parse`, for writers)."""
    lines = [f"# {line}" if line else "#" for line in header.strip().splitlines()]
    lines += [f'format = "{FORMAT}"', f"version = {VERSION}"]
    if max_stress is not None:
        lines.append(f"max_stress = {float(max_stress)!r}  # N/m², S of Eq 3.22")
    if optional_bodies:
        lines.append("optional_bodies = [" + ", ".join(f'"{b}"' for b in optional_bodies) + "]")
    if reference_lengths:
        lines += ["", "[reference_lengths]"] + [f"{k} = {round(v, 12)!r}" for k, v in reference_lengths.items()]
    for p in paths:
        lines += ["", "[[paths]]", f'name = "{p["name"]}"', f'muscle = "{p["muscle"]}"', f'role = "{p["role"]}"']
        if p.get("comment"):
            lines.append(f"# {p['comment']}")
        lines.append("points = [")
        for pt in p["points"]:
            key = "scaled" if "scaled" in pt else "position"
            moving = ""
            if pt.get("moving"):
                mv = pt["moving"]
                mkey = "scaled" if "scaled" in mv else "position"
                moving = f', moving = {{ joint = "{mv["joint"]}", {mkey} = [' + ", ".join(_fmt(row) for row in mv[mkey]) + "] }"
            lines.append(f'  {{ body = "{pt["body"]}", {key} = {_fmt(pt[key])}{moving} }},')
        lines.append("]")
        for ob in p.get("obstacles", []):
            lines += ["[[paths.obstacles]]", f"segment = {ob['segment']}", f'body = "{ob["body"]}"']
            ckey = "centre_scaled" if "centre_scaled" in ob else "centre"
            rkey = "radius_scaled" if "radius_scaled" in ob else "radius"
            lines += [f"{ckey} = {_fmt(ob[ckey])}", f"axis = {_fmt(ob['axis'])}", f"{rkey} = {round(float(ob[rkey]), 12)!r}"]
        if p.get("hill"):
            h = p["hill"]
            lines += ["[paths.hill]", f"pcsa = {float(h['pcsa'])!r}", f"optimal_fiber_length = {float(h['optimal_fiber_length'])!r}"]
            lines.append(f'source = "{h["source"]}"')
    return "\n".join(lines) + "\n"


def write(text, path):
    """Write muscle-file text atomically."""
    return write_text(path, text)


def _spec_text(spec):
    """The TOML array of a function spec (the inverse of :func:`_spec`)."""
    parts = [f'"{spec[0]}"'] + [_spec_text(a) if isinstance(a, tuple) and a and isinstance(a[0], str) else (_exact(a) if isinstance(a, tuple) else repr(float(a))) for a in spec[1:]]
    return "[" + ", ".join(parts) + "]"


def _exact(values):
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def dumps_v2(paths, gravity, passive="none", header=""):
    """Version-2 TOML of :class:`~hand_ocp.musculotendon_paths.MusclePath` objects (points with
    ``active`` ranges, ``opensim_wrap`` tables, Hill numbers as data), for ``hand-ocp import-osim``."""
    lines = [f"# {line}" if line else "#" for line in header.strip().splitlines()]
    lines += [f'format = "{FORMAT}"', "version = 2", f"gravity = {_exact(gravity)}  # m/s², base frame", f'passive = "{passive}"']
    for p in paths:
        if p.obstacles or any(pt.coordinate and not pt.functions for pt in p.points):
            raise ValueError(f"path {p.name}: Garner-Pandy obstacles and polynomial moving points are written by dumps(), not dumps_v2()")
        lines += ["", "[[paths]]", f'name = "{p.name}"', f'muscle = "{p.muscle}"'] + ([f'role = "{p.role}"'] if p.role else []) + ["points = ["]
        for pt in p.points:
            active = f', active = {{ joint = "{pt.active[0]}", range = {_exact(pt.active[1:])} }}' if pt.active else ""
            if pt.functions:
                rows = ", ".join(_exact(r) for r in pt.rotation)
                active += f', moving = {{ joint = "{pt.coordinate}", rotation = [{rows}], functions = [{", ".join(_spec_text(f) for f in pt.functions)}] }}'
            lines.append(f'  {{ body = "{pt.body}", position = {_exact(pt.position)}{active} }},')
        lines.append("]")
        for w in p.wraps:
            ob = w.obstacle
            kind = {Cylinder: "cylinder", Ellipsoid: "ellipsoid", Sphere: "sphere"}[type(ob)]
            lines += ["[[paths.opensim_wrap]]", f'type = "{kind}"', f'name = "{ob.name}"', f'body = "{ob.body}"',
                      "rotation = [" + ", ".join(_exact(row) for row in ob.rotation) + "]", f"translation = {_exact(ob.translation)}",
                      f'quadrant = "{quadrant_name(getattr(ob, "quadrant", None))}"']  # fmt: skip
            if kind == "cylinder":
                lines += [f"radius = {float(ob.radius)!r}", f"length = {float(ob.length)!r}"]
            elif kind == "ellipsoid":
                lines += [f"radii = {_exact(ob.radii)}", f'method = "{ob.method}"']
            else:
                lines += [f"radius = {float(ob.radius)!r}"]
            lines.append(f"points = [{w.start}, {w.end}]")
        if p.hill:
            h = p.hill
            lines += ["[paths.hill]", f"max_isometric_force = {float(h['max_isometric_force'])!r}"]
            lines += [f"{k} = {float(h[k])!r}" for k in HILL_V2 if k in h and not math.isnan(h[k])]
            lines += [f"passive_fiber_force = {'true' if h.get('passive_fiber_force', True) else 'false'}", f'source = "{h.get("source", "")}"']
    return "\n".join(lines) + "\n"
