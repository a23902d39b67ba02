"""Make ``drawn_reference.json``: the points OpenSim 4.6 draws a path through, on paths over
several wrap objects (arm26's TRIlong, the six paths of ``wrap_order.osim``).

Run with OpenSim's Python package in its own environment (see
``make_single_wraps_reference.py``)::

    python tests/data/osim/make_drawn_reference.py

OpenSim draws a path (``GeometryPath::generateDecorations``) through ``getCurrentPath``: a
fixed point at ``getLocationInGround``; a ``PathWrapPoint`` by the surface points of its
``getWrapPath``, expressed in its parent frame, and not by its own location. Only the second
tangent point of a wrap object holds them. Those are the points written here, in drawing
order, with the path's ``getLength``.

Postures: arm26 at the postures of ``arm26_reference.json`` where TRIlong touches two or three
wrap objects (every tenth, and every three-object one); ``wrap_order.osim`` at every tenth
angle of ``wrap_order_reference.json``.
"""

import json
from pathlib import Path

import opensim

HERE = Path(__file__).parent
ARM26 = HERE.parents[2] / "hand_ocp" / "data" / "osim" / "arm26.osim"


def drawn(model, state, name):
    """``(points, kinds, length)``: the drawn points of path ``name`` and what each is."""
    path = model.getMuscles().get(name).getGeometryPath()
    length = path.getLength(state)
    current = path.getCurrentPath(state)
    points, kinds = [], []
    for i in range(current.getSize()):
        point = current.get(i)
        wrap = opensim.PathWrapPoint.safeDownCast(point)
        if wrap is None:
            g = point.getLocationInGround(state)
            points.append([g.get(k) for k in range(3)])
            kinds.append("fixed")
            continue
        surface = wrap.getWrapPath(state)
        frame = wrap.getParentFrame().getTransformInGround(state)
        for j in range(surface.getSize()):
            g = frame.shiftFrameStationToBase(surface.get(j))
            points.append([g.get(k) for k in range(3)])
            kinds.append("surface " + wrap.getWrapObject().getName())
    return points, kinds, length


def sweep(source, muscles, postures):
    model = opensim.Model(str(source))
    state = model.initSystem()
    coordinates = model.getCoordinateSet()
    out = []
    for q in postures:
        for k, value in enumerate(q):
            coordinates.get(k).setValue(state, value, False)
        model.realizePosition(state)
        for name in muscles:
            points, kinds, length = drawn(model, state, name)
            out.append({"muscle": name, "q_rad": list(q), "points_m": points, "kinds": kinds, "length_m": length})
    return out


def main():
    arm = json.loads((HERE / "arm26_reference.json").read_text())
    tri = [m["name"] for m in arm["muscles"]].index("TRIlong")
    engaged = [len(w[tri]) for w in arm["postures"]["wraps_engaged"]]
    two = [k for k, n in enumerate(engaged) if n == 2][::10]
    three = [k for k, n in enumerate(engaged) if n == 3]
    arm_postures = [arm["postures"]["q_rad"][k] for k in sorted(two + three)]
    order = json.loads((HERE / "wrap_order_reference.json").read_text())
    order_postures = [[theta] for theta in order["theta_rad"][::10]]
    reference = {
        "source": "OpenSim 4.6 (opensim-org/opensim-core), GeometryPath.getCurrentPath and PathWrapPoint.getWrapPath; made by make_drawn_reference.py",
        "arm26": sweep(ARM26, ["TRIlong"], arm_postures),
        "wrap_order": sweep(HERE / "wrap_order.osim", order["muscles"], order_postures),
    }
    (HERE / "drawn_reference.json").write_text(json.dumps(reference, indent=0) + "\n")


if __name__ == "__main__":
    main()
