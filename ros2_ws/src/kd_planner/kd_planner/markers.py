"""RViz markers of a motion plan: surfaces, contacts, CoM path and contact forces."""

from __future__ import annotations

from typing import Any

import numpy as np

from kd_core.plan import MotionPlan

FORCE_SCALE_M_PER_N = 0.002  # arrow length per newton of contact force


def plan_markers(plan: MotionPlan, stamp: Any, max_force_arrows: int = 60) -> Any:
    """A ``visualization_msgs/MarkerArray`` of the plan (frame ``world``)."""
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    def marker(ns: str, mid: int, kind: int, rgba: tuple[float, float, float, float]) -> Any:
        m = Marker()
        m.header.frame_id = "world"
        m.header.stamp = stamp
        m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
        m.pose.orientation.w = 1.0
        m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
        return m

    def point(p: np.ndarray) -> Any:
        return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))

    out = MarkerArray()
    clear = Marker()
    clear.action = Marker.DELETEALL
    out.markers.append(clear)
    for i, surface in enumerate(plan.terrain.surfaces):
        m = marker("surfaces", i, Marker.TRIANGLE_LIST, (0.6, 0.6, 0.6, 0.6))
        m.scale.x = m.scale.y = m.scale.z = 1.0
        v = surface.vertices
        for k in range(1, v.shape[0] - 1):
            m.points += [point(v[0]), point(v[k]), point(v[k + 1])]
        out.markers.append(m)
    for i, phase in enumerate(plan.contact_plan.phases):
        m = marker("contacts", i, Marker.SPHERE, (0.1, 0.4, 0.9, 0.9))
        m.pose.position = point(phase.position)
        m.scale.x = m.scale.y = m.scale.z = 0.03
        out.markers.append(m)
    if plan.num_knots:
        m = marker("com", 0, Marker.LINE_STRIP, (0.9, 0.2, 0.1, 1.0))
        m.scale.x = 0.008
        m.points = [point(c) for c in plan.com]
        out.markers.append(m)
        stride = max(1, plan.num_knots // max(1, max_force_arrows // max(1, len(plan.effectors))))
        mid = 0
        for k in range(0, plan.num_knots, stride):
            for e in range(len(plan.effectors)):
                if not plan.contact_active[k, e]:
                    continue
                m = marker("forces", mid, Marker.ARROW, (0.1, 0.8, 0.2, 0.8))
                m.scale.x, m.scale.y, m.scale.z = 0.006, 0.012, 0.012
                start = plan.cops[k, e]
                m.points = [point(start), point(start + FORCE_SCALE_M_PER_N * plan.forces[k, e])]
                out.markers.append(m)
                mid += 1
    return out
