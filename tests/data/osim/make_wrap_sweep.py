"""Make ``wrap_sweep.osim`` and OpenSim 4.6's lengths for it (``wrap_sweep_reference.json``);
with ``--spheres``, ``sphere_quadrants.osim`` and ``sphere_quadrants_reference.json`` (constrained
spheres, the same sweep).

Run with OpenSim's Python package in its own environment (see
``make_single_wraps_reference.py``)::

    python tests/data/osim/make_wrap_sweep.py [--spheres]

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


def _muscle(name, origin, insertion):
    xyz = lambda v: " ".join(repr(float(x)) for x in v)  # noqa: E731
    return f"""<Thelen2003Muscle name="{name}"><GeometryPath name="path"><PathPointSet><objects>
<PathPoint name="{name}-o"><socket_parent_frame>/bodyset/base_{name}</socket_parent_frame><location>{xyz(origin)}</location></PathPoint>
<PathPoint name="{name}-i"><socket_parent_frame>/bodyset/arm</socket_parent_frame><location>{xyz(insertion)}</location></PathPoint>
</objects></PathPointSet><PathWrapSet><objects><PathWrap name="{name}-w"><wrap_object>W_{name}</wrap_object><method>hybrid</method><range>-1 -1</range></PathWrap></objects></PathWrapSet></GeometryPath>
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
        wrap = wrap.replace('name="W"', f'name="W_{name}"')
        bodies.append(body.format(n=f"base_{name}", m=0.0, i="0 0 0 0 0 0", w=f"<WrapObjectSet><objects>{wrap}</objects></WrapObjectSet>"))
        joints.append(f"""<WeldJoint name="weld_{name}"><socket_parent_frame>g_{name}</socket_parent_frame><socket_child_frame>b_{name}</socket_child_frame>
<frames><PhysicalOffsetFrame name="g_{name}"><socket_parent>/ground</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame>
<PhysicalOffsetFrame name="b_{name}"><socket_parent>/bodyset/base_{name}</socket_parent><translation>0 0 0</translation><orientation>0 0 0</orientation></PhysicalOffsetFrame></frames></WeldJoint>""")
        muscles.append(_muscle(name, origin, insertion))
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

    main(SPHERE_CASES, "sphere_quadrants") if "--spheres" in sys.argv else main()
