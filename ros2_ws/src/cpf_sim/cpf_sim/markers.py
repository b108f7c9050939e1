"""The sim's RViz markers (visualization_msgs/MarkerArray, frame ``enu``): the UAVs (a released
one red), the wires coloured by tension (none for a released hook), the load and its trail. A
rigid load (cpf_sim.rigid; docs/rigid_load.md) is its box, in its attitude, with the wires to its
attachment points."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Vector3
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from .state import rotation_to_quaternion
from .viz import NED_TO_ENU, ned_to_enu, tension_colors


def marker_array(s, info, released, trail, nominal_tension: float, stamp, body=None) -> MarkerArray:
    """Markers of state ``s`` (cpf_sim.state.SimState) with its StepInfo ``info``; ``released``
    (N,) bool; ``trail``: [(step, load position [m, ned])]; ``stamp``: builtin_interfaces/Time;
    ``body``: the rigid load's cpf_core.payload.RigidLoad (None: a point mass)."""
    header = Header(stamp=stamp, frame_id='enu')
    uav = ned_to_enu(s.p).tolist()
    load = ned_to_enu(s.pl).tolist()
    n = len(uav)
    if body is None:
        ends = [load] * n
    else:
        from .rigid import quat_to_matrix
        R = quat_to_matrix(s.ql)
        ends = ned_to_enu(s.pl + body.attach @ R.T).tolist()      # the attachment points

    def marker(mid, kind, ns, scale, rgba, points=(), colors=()):
        m = Marker(header=header, ns=ns, id=mid, type=kind, action=Marker.ADD)
        m.pose.orientation.w = 1.0
        m.scale = Vector3(x=scale, y=scale, z=scale)
        m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
        m.points = [Point(x=a[0], y=a[1], z=a[2]) for a in points]
        m.colors = [ColorRGBA(r=c[0], g=c[1], b=c[2], a=c[3]) for c in colors]
        return m

    rgba = tension_colors(info.tension, info.taut, nominal_tension).tolist()
    wire_pts, wire_cols = [], []
    for i in range(n):
        if released[i]:
            continue                       # a released hook: no wire
        wire_pts += [uav[i], ends[i]]
        wire_cols += [rgba[i], rgba[i]]
    path = ned_to_enu(np.array([pt for _, pt in trail])).tolist() if len(trail) > 1 else []
    lost = [(0.9, 0.1, 0.1, 1.0) if released[i] else (0.1, 0.3, 0.9, 1.0) for i in range(n)]
    ms = [marker(0, Marker.SPHERE_LIST, 'uavs', 0.5, (0.1, 0.3, 0.9, 1.0), uav, lost),
          marker(1, Marker.LINE_LIST, 'wires', 0.03, (1.0, 1.0, 1.0, 1.0), wire_pts, wire_cols),
          marker(2, Marker.SPHERE, 'load', 0.3, (0.9, 0.5, 0.1, 1.0))]
    ms[2].pose.position = Point(x=load[0], y=load[1], z=load[2])
    if body is not None:                   # the box, its axes the body's mapped to ENU
        ms[2].type = Marker.CUBE
        ms[2].scale = Vector3(x=float(body.sides[0]), y=float(body.sides[1]), z=float(body.sides[2]))
        q = rotation_to_quaternion(NED_TO_ENU @ R)
        o = ms[2].pose.orientation
        o.x, o.y, o.z, o.w = (float(c) for c in q)
    if path:
        ms.append(marker(3, Marker.LINE_STRIP, 'trail', 0.02, (0.9, 0.5, 0.1, 0.6), path))
    return MarkerArray(markers=ms)
