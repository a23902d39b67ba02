"""Make ``wrap_sweep.osim`` and OpenSim 4.6's lengths for it (``wrap_sweep_reference.json``);
with ``--spheres``, ``sphere_quadrants.osim`` and ``sphere_quadrants_reference.json`` (constrained
spheres, the same sweep); with ``--order``, ``wrap_order.osim`` and its reference (two wrap
objects on a path, whose order OpenSim swaps after its first round).

Run with OpenSim's Python package in its own environment (see
``make_single_wraps_reference.py``)::

    python tests/data/osim/make_wrap_sweep.py [--spheres | --order]

The model: a body ``arm`` on a ``PinJoint`` (``theta``, about z) over a welded ``base``. Each
muscle runs from a point on ``base`` to a point on ``arm`` 0.1 m from the axis, over one wrap
object fixed in ``base``; sweeping ``theta`` over a full turn drives every wrap through its
cases: clear, cut, the near and the far side, short and long wraps, both ends on the
inactive side of a constrained quadrant, tangent points beyond a short cylinder's length.
"""

import json
from pathlib import Path

import numpy as np
import opensim

HERE = Path(__file__).parent
H = 1e-6
#: (muscle, wrap object XML, origin on base, insertion on arm)
CASES = [
    ("cyl_all", '<WrapCylinder name="W"><xyz_body_rotation>0.1 -0.2 0</xyz_body_rotation><translation>0 0 0</translation><quadrant>all</quadrant><radius>0.03</radius><length>0.2</length></WrapCylinder>', (-0.1, 0.02, -0.02), (0.1, 0.0, 0.03)),
    ("cyl_py", '<WrapCylinder name="W"><xyz_body_rotation>0 0 0</xyz_body_rotation><translation>0 0 0</translation><quadrant>+y</quadrant><radius>0.03</radius><length>0.2</length></WrapCylinder>', (-0.1, 0.02, -0.02), (0.1, 0.0, 0.03)),
    ("cyl_mx", '<WrapCylinder name="W"><xyz_body_rotation>0 0 0.3</xyz_body_rotation><translation>0.005 0 0</translation><quadrant>-x</quadrant><radius>0.025</radius><length>0.2</length></WrapCylinder>', (-0.1, 0.02, 0.01), (0.1, 0.0, -0.02)),
    ("cyl_my_short", '<WrapCylinder name="W"><xyz_body_rotation>0.2 0 0</xyz_body_rotation><translation>0 0.01 0</translation><quadrant>-y</quadrant><radius>0.03</radius><length>0.03</length></WrapCylinder>', (-0.1, 0.03, -0.04), (0.1, 0.0, 0.05)),
    ("cyl_px", '<WrapCylinder name="W"><xyz_body_rotation>0 0 0</xyz_body_rotation><translation>0 0 0</translation><quadrant>+x</quadrant><radius>0.03</radius><length>0.2</length></WrapCylinder>', (-0.1, 0.02, -0.02), (0.1, 0.0, 0.03)),
    ("cyl_py_below", '<WrapCylinder name="W"><xyz_body_rotation>0 0 0</xyz_body_rotation><translation>0 0 0</translation><quadrant>+y</quadrant><radius>0.03</radius><length>0.2</length></WrapCylinder>', (0.01, -0.1, 0.02), (0.1, 0.0, -0.03)),
    ("sph_all", '<WrapSphere name="W"><xyz_body_rotation>0 0 0</xyz_body_rotation><translation>0.002 0.001 0</translation><quadrant>all</quadrant><radius>0.028</radius></WrapSphere>', (-0.1, 0.02, -0.02), (0.1, 0.0, 0.03)),
    ("ell_all", '<WrapEllipsoid name="W"><xyz_body_rotation>0.1 0.2 0.3</xyz_body_rotation><translation>0 0 0</translation><quadrant>all</quadrant><dimensions>0.035 0.025 0.03</dimensions></WrapEllipsoid>', (-0.1, 0.02, -0.02), (0.1, 0.0, 0.03)),
    ("ell_py", '<WrapEllipsoid name="W"><xyz_body_rotation>0 0 0</xyz_body_rotation><translation>0 0 0</translation><quadrant>+y</quadrant><dimensions>0.035 0.025 0.03</dimensions></WrapEllipsoid>', (-0.1, 0.02, -0.02), (0.1, 0.0, 0.03)),
]


#: ``sphere_quadrants.osim``: constrained spheres, each quadrant's branches (both ends on the
#: inactive side, the far way round, the line's closest point on either side)
SPHERE_CASES = [
    ("sph_py", '<WrapSphere name="W"><xyz_body_rotation>0 0 0</xyz_body_rotation><translation>0.002 0.001 0</translation><quadrant>+y</quadrant><radius>0.028</radius></WrapSphere>', (-0.1, 0.02, -0.02), (0.1, 0.0, 0.03)),
    ("sph_my", '<WrapSphere name="W"><xyz_body_rotation>0 0 0</xyz_body_rotation><translation>0.002 0.001 0</translation><quadrant>-y</quadrant><radius>0.028</radius></WrapSphere>', (-0.1, 0.02, -0.02), (0.1, 0.0, 0.03)),
    ("sph_mx", '<WrapSphere name="W"><xyz_body_rotation>0 0 0.3</xyz_body_rotation><translation>0.005 0 0</translation><quadrant>-x</quadrant><radius>0.025</radius></WrapSphere>', (-0.1, 0.02, 0.01), (0.1, 0.0, -0.02)),
    ("sph_pz", '<WrapSphere name="W"><xyz_body_rotation>0.2 0 0</xyz_body_rotation><translation>0 0.01 0</translation><quadrant>+z</quadrant><radius>0.03</radius></WrapSphere>', (-0.1, 0.03, -0.04), (0.1, 0.0, 0.05)),
    # ends close to the sphere, one on the inactive side: "wrapped" and far-side wraps, whose
    # surface length OpenSim makes negative (R (phi - 2 pi))
    ("sph_py_far", '<WrapSphere name="W"><xyz_body_rotation>0 0 0</xyz_body_rotation><translation>0 0 0</translation><quadrant>+y</quadrant><radius>0.028</radius></WrapSphere>', (0.0269, -0.0051, 0.0072), (0.036, -0.0136, -0.0678)),
]


def _sphere(centre, radius):
    return f'<WrapSphere name="W"><xyz_body_rotation>0 0 0</xyz_body_rotation><translation>{" ".join(map(repr, centre))}</translation><quadrant>all</quadrant><radius>{radius!r}</radius></WrapSphere>'


#: ``wrap_order.osim``: two wrap objects on a path origin -> via -> insertion, built so that
#: OpenSim swaps their order after its first round (``GeometryPath::applyWrapObjects``: the
#: first object did not wrap the last segment it tried and the second had an end inside it).
#: ``B`` (a sphere, or a cylinder along z) wraps origin -> via and holds the insertion inside
#: it for theta near 90 deg (about 1.38-1.76 rad); ``A``, listed first, misses both straight
#: segments but is cut by a segment from ``B``'s tangent point, so the order of the later
#: rounds changes the path. In the ``rem`` cases ``A`` also wraps origin -> via, so the swap
#: removes ``A``'s tangent points; ``ba`` lists the same objects the other way round (no swap).
ORDER_ORIGIN, ORDER_VIA, ORDER_INSERTION = (-0.1, 0.02, 0.0), (0.05, 0.12, 0.0), (0.1, 0.0, 0.015)
ORDER_B = _sphere((0.0, 0.1, 0.01), 0.02)
ORDER_B_CYLINDER = '<WrapCylinder name="W"><xyz_body_rotation>0 0 0</xyz_body_rotation><translation>0.0 0.1 0.01</translation><quadrant>all</quadrant><radius>0.02</radius><length>0.1</length></WrapCylinder>'
ORDER_CASES = [
    (name, wraps, (ORDER_ORIGIN, ORDER_VIA), ORDER_INSERTION)
    for name, wraps in [
        ("ab_cut", (_sphere((0.0191, 0.0931, -0.0066), 0.006), ORDER_B)),
        ("ab_cut_near", (_sphere((0.0245, 0.0978, -0.0056), 0.006), ORDER_B)),
        ("ab_rem", (_sphere((-0.0325, 0.065, -0.0036), 0.004), ORDER_B)),
        ("ab_rem_wide", (_sphere((-0.0235, 0.0691, 0.0039), 0.006), ORDER_B)),
        ("ab_cylinder", (_sphere((0.0037, 0.0909, -0.0057), 0.006), ORDER_B_CYLINDER)),
        ("ba_cut", (ORDER_B, _sphere((0.0191, 0.0931, -0.0066), 0.006))),
    ]
]


def _muscle(name, origin, insertion, wraps=1):
    """A muscle from ``origin`` (a point on its base, or a tuple of them: origin and via points)
    to ``insertion`` on ``arm``, over ``wraps`` wrap objects (``W_<name>``, or ``W_<name>_<k>``
    in PathWrapSet order when there are several)."""
    xyz = lambda v: " ".join(repr(float(x)) for x in v)  # noqa: E731
    on_base = [origin] if np.ndim(origin[0]) == 0 else list(origin)
    suffix = [""] if wraps == 1 else [f"_{k}" for k in range(wraps)]
    names = [f"{name}-o"] + [f"{name}-v{k}" for k in range(1, len(on_base))]
    points = "".join(f"""<PathPoint name="{p}"><socket_parent_frame>/bodyset/base_{name}</socket_parent_frame><location>{xyz(x)}</location></PathPoint>
""" for p, x in zip(names, on_base))
    wrap_set = "".join(f'<PathWrap name="{name}-w{s}"><wrap_object>W_{name}{s}</wrap_object><method>hybrid</method><range>-1 -1</range></PathWrap>' for s in suffix)
    return f"""<Thelen2003Muscle name="{name}"><GeometryPath name="path"><PathPointSet><objects>
{points}<PathPoint name="{name}-i"><socket_parent_frame>/bodyset/arm</socket_parent_frame><location>{xyz(insertion)}</location></PathPoint>
</objects></PathPointSet><PathWrapSet><objects>{wrap_set}</objects></PathWrapSet></GeometryPath>
<max_isometric_force>100</max_isometric_force><optimal_fiber_length>0.1</optimal_fiber_length><tendon_slack_length>0.05</tendon_slack_length>
<pennation_angle_at_optimal>0</pennation_angle_at_optimal><max_contraction_velocity>10</max_contraction_velocity></Thelen2003Muscle>"""


def model_text(cases=CASES, model_name="wrap_sweep"):
    bodies, joints, muscles = [], [], []
    body = '<Body name="{n}"><mass>{m}</mass><mass_center>0 0 0</mass_center><inertia>{i}</inertia>{w}</Body>'
    bodies.append(body.format(n="arm", m=1.0, i="0.01 0.01 0.01 0 0 0", w=""))
    joints.append("""<PinJoint name="pin"><socket_parent_frame>ground_offset</socket_parent_frame><socket_child_frame>arm_offset</socket_child_frame>
<coordinates><Coordinate name="theta"><default_value>0</default_value><range>-3.2 3.2</range><locked>false</locked></Coordinate></coordinates>
<frames><PhysicalOffsetFrame name="ground_offset"><socket_parent>/ground</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="arm_offset"><socket_parent>/bodyset/arm</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame></frames></PinJoint>""")
    for name, wrap, origin, insertion in cases:
        count = 1 if isinstance(wrap, str) else len(wrap)
        wrap = "".join(w.replace('name="W"', f'name="W_{name}_{k}"') for k, w in enumerate(wrap)) if count > 1 else wrap.replace('name="W"', f'name="W_{name}"')
        bodies.append(body.format(n=f"base_{name}", m=0.0, i="0 0 0 0 0 0", w=f"<WrapObjectSet><objects>{wrap}</objects></WrapObjectSet>"))
        joints.append(f"""<WeldJoint name="weld_{name}"><socket_parent_frame>g_{name}</socket_parent_frame><socket_child_frame>b_{name}</socket_child_frame>
<frames><PhysicalOffsetFrame name="g_{name}"><socket_parent>/ground</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="b_{name}"><socket_parent>/bodyset/base_{name}</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame></frames></WeldJoint>""")
        muscles.append(_muscle(name, origin, insertion, count))
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="{model_name}"><gravity>0 -9.80665 0</gravity>
<BodySet name="bodyset"><objects>{''.join(bodies)}</objects></BodySet>
<JointSet name="jointset"><objects>{''.join(joints)}</objects></JointSet>
<ForceSet name="forceset"><objects>{''.join(muscles)}</objects></ForceSet>
</Model></OpenSimDocument>
"""


def main(cases=CASES, stem="wrap_sweep"):
    path = HERE / f"{stem}.osim"
    path.write_text(model_text(cases, stem))
    model = opensim.Model(str(path))
    state = model.initSystem()
    coord = model.getCoordinateSet().get(0)
    muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]

    def lengths(x):
        coord.setValue(state, float(x), False)
        model.realizePosition(state)
        return [m.getLength(state) for m in muscles]

    thetas = np.linspace(-3.1, 3.1, 621)
    L = [lengths(x) for x in thetas]
    FD = [(-(np.array(lengths(x + H)) - np.array(lengths(x - H))) / (2 * H)).tolist() for x in thetas]
    out = {"source": f"OpenSim {opensim.__version__}, {path.name}", "muscles": [m.getName() for m in muscles],
           "theta_rad": thetas.tolist(), "lengths_m": L, "fd_minus_dl_dq_m": FD, "fd_step": H}
    (HERE / f"{stem}_reference.json").write_text(json.dumps(out))
    print("wrote", path, f"and {stem}_reference.json")


if __name__ == "__main__":
    import sys

    if "--spheres" in sys.argv:
        main(SPHERE_CASES, "sphere_quadrants")
    elif "--order" in sys.argv:
        main(ORDER_CASES, "wrap_order")
    else:
        main()
