"""The sim's RViz markers (cpf_sim.markers): a point-mass load is a sphere with every wire to its
centre; a rigid load (issue 32) is its box, its scale the box's sides and its orientation the load's
attitude mapped to ENU, with each wire to its attachment point; a released hook has no wire."""
import math

import numpy as np
from builtin_interfaces.msg import Time
from visualization_msgs.msg import Marker

from sim_testutil import paper_params
from cpf_core.payload import RigidLoad
from cpf_sim.dynamics import Dynamics
from cpf_sim.initial import hover_state, rigid_hover_state
from cpf_sim.markers import marker_array
from cpf_sim.rigid import quat_to_matrix
from cpf_sim.viz import NED_TO_ENU, ned_to_enu

BOX = (0.8, 0.6, 0.3)


def _wire_ends(ms):
    w = next(m for m in ms.markers if m.ns == 'wires')
    pts = np.array([(p.x, p.y, p.z) for p in w.points])
    return pts[0::2], pts[1::2]


def test_a_point_mass_is_a_sphere_with_every_wire_to_its_centre_and_no_wire_on_a_released_hook():
    P = paper_params(3)
    s, f = _point_hover(P)
    info = Dynamics(P).evaluate(s, (f, np.zeros(3)))
    ms = marker_array(s, info, np.array([False, True, False]), [], 10.0, Time())
    load = next(m for m in ms.markers if m.ns == 'load')
    assert load.type == Marker.SPHERE
    top, bottom = _wire_ends(ms)
    assert len(top) == 2                                          # UAV 2's hook has released
    np.testing.assert_allclose(bottom, np.tile(ned_to_enu(s.pl), (2, 1)))
    np.testing.assert_allclose(top, ned_to_enu(s.p[[0, 2]]))


def _point_hover(P):
    from cpf_core.geometry import formation_offsets
    load = np.array([0.0, 0.0, -10.0])
    rho = formation_offsets(np.full(3, math.radians(60.0)), 2 * np.pi * np.arange(3) / 3, P.wire_length)
    return hover_state(P, load + rho, load)


def test_a_rigid_load_is_its_box_in_its_attitude_with_the_wires_to_its_attachment_points():
    corners = RigidLoad.box(2.0, BOX, np.zeros((1, 3))).top_corners()
    P = paper_params(4, load_mass=2.0, rigid_load=RigidLoad.box(2.0, BOX, corners))
    out = corners * [1.0, 1.0, 0.0]
    out /= np.linalg.norm(out, axis=1)[:, None]
    u = out * 0.5 - np.array([0.0, 0.0, math.sqrt(0.75)])
    q = np.array([0.05, -0.02, 0.38, 0.92])
    q /= np.linalg.norm(q)
    u = u @ quat_to_matrix(q).T                                    # the wires turn with the box
    s, f, _ = rigid_hover_state(P, u, [1.0, 2.0, -10.0], q, max_imbalance=0.5)   # tilted: not at rest
    info = Dynamics(P).evaluate(s, (f, np.zeros(4)))
    ms = marker_array(s, info, np.zeros(4, dtype=bool), [], 5.0, Time(), body=P.rigid_load)
    box = next(m for m in ms.markers if m.ns == 'load')
    assert box.type == Marker.CUBE
    assert (box.scale.x, box.scale.y, box.scale.z) == BOX
    np.testing.assert_allclose((box.pose.position.x, box.pose.position.y, box.pose.position.z), ned_to_enu(s.pl))
    # the marker's orientation turns the box's axes as the load's attitude does, seen in ENU
    o = box.pose.orientation
    R_marker = quat_to_matrix((o.x, o.y, o.z, o.w))
    np.testing.assert_allclose(R_marker, NED_TO_ENU @ quat_to_matrix(s.ql), atol=1e-12)
    top, bottom = _wire_ends(ms)
    np.testing.assert_allclose(bottom, ned_to_enu(s.pl + corners @ quat_to_matrix(s.ql).T), atol=1e-12)
    np.testing.assert_allclose(top, ned_to_enu(s.p))
    np.testing.assert_allclose(np.linalg.norm(top - bottom, axis=1), P.wire_length, atol=1e-9)
