"""Make ``arm26_single_wraps.osim`` and OpenSim 4.6's lengths for it (``arm26_single_wraps_reference.json``).

Run with OpenSim's Python package, in its own environment (never in one process with
CasADi, whose bundled libcasadi clashes with OpenSim's)::

    python -m venv /tmp/osim && /tmp/osim/bin/pip install opensim==4.6 numpy
    /tmp/osim/bin/python tests/data/osim/make_single_wraps_reference.py

The variant of arm26 puts each of arm26's wrap objects alone on a path, so that OpenSim's
single-wrap rules are compared one object at a time: TRIlong keeps only the constrained
cylinder ``TRIlongglen`` (quadrant ``x``), and a copy of it, ``TRIlong_hh``, only the
constrained ellipsoid ``TRIlonghh`` (quadrant ``z``). The postures are those of
``arm26_reference.json``; the lengths are ``Muscle.getLength`` and ``-dl/dq`` central
differences with h = 1e-6 rad, as there.
"""

import copy
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import opensim

HERE = Path(__file__).parent
SOURCE = HERE.parents[2] / "hand_ocp" / "data" / "osim" / "arm26.osim"
H = 1e-6


def variant():
    tree = ET.parse(SOURCE)
    forces = tree.getroot().find("Model/ForceSet/objects")
    tri = next(m for m in forces if m.get("name") == "TRIlong")
    hh = copy.deepcopy(tri)
    hh.set("name", "TRIlong_hh")
    for muscle, keep in ((tri, "TRIlongglen"), (hh, "TRIlonghh")):
        wraps = muscle.find("GeometryPath/PathWrapSet/objects")
        for w in list(wraps):
            if w.find("wrap_object").text.strip() != keep:
                wraps.remove(w)
        for pp in muscle.iter("PathPoint"):
            pp.set("name", pp.get("name").replace("TRIlong", muscle.get("name")))
    forces.insert(list(forces).index(tri) + 1, hh)
    out = HERE / "arm26_single_wraps.osim"
    tree.write(out, xml_declaration=True, encoding="UTF-8")
    return out


def main():
    path = variant()
    q_all = json.loads((HERE / "arm26_reference.json").read_text())["postures"]["q_rad"]
    model = opensim.Model(str(path))
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(i) for i in range(model.getCoordinateSet().getSize())]
    muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]

    def lengths(q):
        for c, x in zip(coords, q):
            c.setValue(state, float(x), False)
        model.realizePosition(state)
        return np.array([m.getLength(state) for m in muscles])

    L, FD = [], []
    for q in q_all:
        L.append(lengths(q).tolist())
        cols = []
        for k in range(len(coords)):
            e = np.zeros(len(coords))
            e[k] = H
            cols.append(-(lengths(np.array(q) + e) - lengths(np.array(q) - e)) / (2 * H))
        FD.append(np.array(cols).T.tolist())
    out = {"source": f"OpenSim {opensim.__version__}, {path.name}", "muscles": [m.getName() for m in muscles],
           "coordinates": [c.getName() for c in coords], "q_rad": q_all, "lengths_m": L, "fd_minus_dl_dq_m": FD, "fd_step": H}
    (HERE / "arm26_single_wraps_reference.json").write_text(json.dumps(out))
    print("wrote", path, "and arm26_single_wraps_reference.json")


if __name__ == "__main__":
    main()
