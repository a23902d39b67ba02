"""What a URDF must be before hand_ocp builds a model from it: one clear error naming the
element, instead of a parser's stack trace, a validator's bare "failed", or a silent model
(a zero axis, a second root, a joint without its range of motion).
"""

from __future__ import annotations

import contextlib
import io
import logging
from xml.etree import ElementTree

import numpy as np


def _numbers(element, attribute, owner, count):
    """The ``count`` floats of ``element.get(attribute)``, or a ValueError naming them."""
    raw = element.get(attribute)
    try:
        values = [float(v) for v in (raw or "").split()]
    except ValueError:
        values = []
    if len(values) != count or not all(np.isfinite(values)):
        raise ValueError(f"URDF {owner}: <{element.tag} {attribute}='{raw}'> must be {count} finite number(s)")
    return values


def _check_tree(root):
    """Unique names, existing parent and child links, one root link, no loops."""
    links = [link.get("name") for link in root.iter("link")]
    joints = list(root.iter("joint"))
    for kind, names in (("link", links), ("joint", [j.get("name") for j in joints])):
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise ValueError(f"URDF {kind} name(s) {repeated} appear more than once")
    parent_of = {}
    for joint in joints:
        ends = {}
        for end in ("parent", "child"):
            element = joint.find(end)
            ends[end] = None if element is None else element.get("link")
            if ends[end] not in links:
                raise ValueError(f"URDF joint '{joint.get('name')}': its {end} link {ends[end]!r} is not a <link> of the file")
        if ends["child"] in parent_of:
            raise ValueError(f"URDF link '{ends['child']}' is the child of two joints ('{parent_of[ends['child']][0]}' and '{joint.get('name')}')")
        parent_of[ends["child"]] = (joint.get("name"), ends["parent"])
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        raise ValueError(f"URDF has {len(roots)} root links {roots[:5]} (links that are no joint's child); a hand model is one tree")
    for link in links:  # every chain of parents must end at the root
        seen = {link}
        while link in parent_of:
            link = parent_of[link][1]
            if link in seen:
                raise ValueError(f"URDF joints form a loop through link '{link}'")
            seen.add(link)


def complete_limits(text):
    """The URDF text with ``effort="0" velocity="0"`` added to every ``<limit>`` that lacks them.

    URDF (and Pinocchio's parser) require both, but nothing in hand_ocp uses actuator limits:
    a user's URDF need not invent them. The caller's file is not touched.
    """
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError:
        return text  # check_urdf_physics says what is wrong with it
    missing = [lim for lim in root.iter("limit") if lim.get("effort") is None or lim.get("velocity") is None]
    if not missing:
        return text
    for lim in missing:
        lim.set("effort", lim.get("effort") or "0")
        lim.set("velocity", lim.get("velocity") or "0")
    return ElementTree.tostring(root, encoding="unicode")


def check_urdf_physics(text):
    """Refuse, with the element named, what no hand model can be: a malformed XML file, a link
    tree that is not one tree (repeated names, missing links, two roots, loops), joints other
    than revolute/prismatic/fixed, a movable joint without ``<limit>``, with lower >= upper or a
    zero axis, a malformed number, a non-positive mass or a negative principal inertia."""
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        raise ValueError(f"malformed URDF: not well-formed XML ({exc})") from None
    _check_tree(root)
    for joint in root.iter("joint"):
        name, kind = joint.get("name", "?"), joint.get("type", "?")
        if kind not in ("revolute", "prismatic", "fixed"):
            raise ValueError(f"URDF joint '{name}' is of type '{kind}'; hand_ocp models take revolute, prismatic and fixed joints (split multi-DoF joints)")
        origin = joint.find("origin")
        for attribute in ("xyz", "rpy") if origin is not None else ():
            if origin.get(attribute) is not None:
                _numbers(origin, attribute, f"joint '{name}'", 3)
        if kind == "fixed":
            continue
        axis = joint.find("axis")
        if axis is not None and not np.linalg.norm(_numbers(axis, "xyz", f"joint '{name}'", 3)) > 1e-12:
            raise ValueError(f"URDF joint '{name}': its axis is the zero vector")
        limit = joint.find("limit")
        if limit is None or limit.get("lower") is None or limit.get("upper") is None:
            raise ValueError(f"URDF joint '{name}' has no <limit lower=... upper=...>: hand_ocp needs its range of motion")
        (lower,), (upper,) = _numbers(limit, "lower", f"joint '{name}'", 1), _numbers(limit, "upper", f"joint '{name}'", 1)
        if not lower < upper:
            raise ValueError(f"URDF joint '{name}': lower limit {limit.get('lower')} is not below upper limit {limit.get('upper')}")
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        if mass is not None and not _numbers(mass, "value", f"link '{link.get('name')}'", 1)[0] > 0:
            raise ValueError(f"URDF link '{link.get('name')}' has mass {mass.get('value')}; masses must be positive (kg)")
        inertia = inertial.find("inertia")
        if inertia is not None and any(_numbers(inertia, k, f"link '{link.get('name')}'", 1)[0] < 0 for k in ("ixx", "iyy", "izz") if inertia.get(k) is not None):
            raise ValueError(f"URDF link '{link.get('name')}' has a negative principal inertia (kg·m²)")


@contextlib.contextmanager
def _captured_log(name):
    """The messages a library logs (at WARNING and above) inside the block, kept, not printed."""
    said = []

    class Keep(logging.Handler):
        def emit(self, record):
            said.append(record.getMessage())

    logger, handler = logging.getLogger(name), Keep(logging.WARNING)
    logger.addHandler(handler)
    propagate, logger.propagate = logger.propagate, False
    try:
        yield said
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


def validate_urdf(text):
    """Parse URDF text with yourdfpy and return the URDF object; raise ValueError if invalid."""
    import yourdfpy  # lazy: yourdfpy pulls in trimesh (about 1 s), needed only to validate

    check_urdf_physics(text)

    try:
        robot = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=False, load_meshes=False)
    except Exception as exc:  # yourdfpy raises several parser error types
        raise ValueError(f"malformed URDF: {exc}") from exc
    with _captured_log("yourdfpy") as said:
        valid = robot.validate()
    if not valid:
        raise ValueError("URDF failed yourdfpy validation: " + ("; ".join(said) or "no reason given"))
    return robot
