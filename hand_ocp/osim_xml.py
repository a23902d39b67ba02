"""Element readers of an OpenSim ``.osim`` file, shared by :mod:`hand_ocp.osim` (the model)
and its marker set: numbers, texts, frames and the one error type, each naming the element."""

from __future__ import annotations

import math

import numpy as np


class OsimError(ValueError):
    """A ``.osim`` file hand_ocp cannot read; the message names the element."""


def numbers(el, tag, n, where, default=None):
    """``n`` finite numbers from ``<tag>`` of ``el`` (``default`` where it is absent), else an :class:`OsimError` naming ``where``."""
    node = el.find(tag)
    if node is None or node.text is None or not node.text.strip():
        if default is not None:
            return np.array(default, dtype=float)
        raise OsimError(f"{where}: missing <{tag}>")
    try:
        values = np.array([float(x) for x in node.text.split()])
    except ValueError:
        raise OsimError(f"{where}: <{tag}> is not numbers: {node.text.strip()!r}") from None
    if values.shape != (n,) or not np.all(np.isfinite(values)):
        raise OsimError(f"{where}: <{tag}> needs {n} finite numbers, got {node.text.strip()!r}")
    return values


def number(el, tag, where, default=None):
    """One finite number from ``<tag>``; see :func:`numbers`."""
    return float(numbers(el, tag, 1, where, None if default is None else [default])[0])


def text(el, tag, default=""):
    """The stripped text of ``<tag>``, ``default`` where it is absent."""
    node = el.find(tag)
    return default if node is None or node.text is None else node.text.strip()


def body_fixed_xyz(angles):
    """Rotation of OpenSim's body-fixed X-Y-Z sequence: ``Rx(a) Ry(b) Rz(c)``."""
    return axis_rotation((1, 0, 0), angles[0]) @ axis_rotation((0, 1, 0), angles[1]) @ axis_rotation((0, 0, 1), angles[2])


def axis_rotation(axis, angle):
    """Rotation by ``angle`` (rad) about ``axis`` (Rodrigues)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def pose(R, p):
    """The 4 x 4 homogeneous transform of rotation ``R`` and translation ``p``."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def children(el, path):
    """The child elements of ``el.find(path)``, none where it is absent."""
    node = el.find(path)
    return [] if node is None else list(node)


def body_of(socket):
    """Body name of a socket path such as ``/bodyset/r_humerus``, ``/ground`` or ``../base``."""
    return socket.strip().rstrip("/").split("/")[-1]
