# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
What a 3D viewer or a plot draws: visualization_msgs markers and hand-speed arrays from arrays.

Every marker is in the frame :data:`FRAME` (``shoulder``, the root link of the arm's URDF,
:mod:`mtc_planner.core.urdf`: X right, Y forward in the arm's plane, Z up), in metres, at
z = 0, and carries a namespace, an id, a lifetime and the stamp of the data it draws. The
namespaces, by the node that owns the data:

=================  ==============  ====================================================  =========
namespace          node, topic     what (ids)                                            lifetime
=================  ==============  ====================================================  =========
``arm``            arm_sim,        the arm as a stick figure (0: links, LINE_STRIP;     a few
                   arm_markers     1: joints and hand, SPHERE_LIST), stamped with the    periods
                                   joint_states sample it draws
``executed_path``  arm_sim,        hand path of the last rollout (0, LINE_STRIP)        forever
                   arm_markers
``planned_path``   planner,        hand path of the latest successful plan (0)          forever
                   plan_markers
``plan_points``    planner,        start (0, green), goal (1, red), via points          forever
                   plan_markers    (2, 3, ..., blue), SPHERE; cleared by DELETEALL
                                   before each plan
``ilc_paths``      ilc,            measured hand path of iteration k (id k), coloured   forever
                   ilc_markers     from red (first) to green (last); cleared by
                                   DELETEALL when a goal's first iteration arrives
=================  ==============  ====================================================  =========

"Forever" markers (lifetime 0) are replaced by the next message with the same namespace and
id; DELETEALL (with its namespace set) clears a namespace whose number of ids varies.
Paths carry at most :data:`MAX_PATH_POINTS` points, evenly spaced in samples, both ends
included: a viewer needs no more, and a 10 s rollout at 1 kHz would otherwise cost tens of
milliseconds of message building in the simulator.

Hand speed for plots (``planned_hand_speed``, ``executed_hand_speed``): a
std_msgs/Float64MultiArray of |dp/dt| in m/s, one value per sample of the plan or rollout
(the layout's ``label`` says the sample period), by second-order finite differences of the
hand path (:func:`numpy.gradient`), so planner and simulator compute it alike.
"""

from array import array
import math
import struct

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA, Float64MultiArray, MultiArrayDimension, String
from visualization_msgs.msg import Marker, MarkerArray

__all__ = ['FRAME', 'MAX_PATH_POINTS', 'NAMESPACES', 'latched_qos', 'stick_figure', 'StickFigure',
           'path_marker', 'plan_markers', 'ilc_iteration_markers', 'iteration_colour',
           'hand_speed_msg', 'robot_description_msg', 'figure_lifetime']

#: Frame of every marker: the URDF's root link.
FRAME = 'shoulder'
#: Most points a path marker carries.
MAX_PATH_POINTS = 200
#: The namespaces, each with its owner (see the module docstring).
NAMESPACES = {'arm': 'arm_sim', 'executed_path': 'arm_sim', 'planned_path': 'planner',
              'plan_points': 'planner', 'ilc_paths': 'ilc'}

# Sizes, m: line widths and sphere diameters.
_LINK_WIDTH = 0.02
_JOINT_DIAMETER = 0.035
_PATH_WIDTH = 0.004
_POINT_DIAMETER = 0.015
_GREY = (0.55, 0.55, 0.6, 1.0)
_JOINT = (0.15, 0.15, 0.2, 1.0)
_PLANNED = (0.2, 0.45, 0.95, 1.0)
_EXECUTED = (0.95, 0.5, 0.1, 1.0)
_START, _GOAL, _VIA = (0.1, 0.75, 0.2, 1.0), (0.9, 0.15, 0.1, 1.0), (0.2, 0.4, 0.9, 1.0)
# Iteration colours run from the first to the last along this ramp (red, yellow, green).
_RAMP = np.array([(0.9, 0.15, 0.1), (0.95, 0.75, 0.1), (0.1, 0.7, 0.25)])
# Fraction of the ramp left after each iteration: 1 - 0.6^k reaches green as learning
# converges within a handful of iterations.
_RAMP_RATE = 0.6
# Stick-figure lifetime in periods of its publication (and at least this many seconds), so
# that a late sample does not blink it off, but a stopped simulator's arm disappears.
_FIGURE_PERIODS = 5.0
_FIGURE_MIN_LIFETIME = 1.0


def latched_qos():
    """Return reliable, transient-local, depth-1 QoS: a late subscriber gets the latest."""
    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def figure_lifetime(rate):
    """Return the stick figure's lifetime, s, for a publication rate in Hz."""
    return max(_FIGURE_MIN_LIFETIME, _FIGURE_PERIODS / float(rate))


def _colour(rgba):
    return ColorRGBA(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3]))


def _points(xy):
    """Return geometry_msgs/Point at z = 0 for positions (m, 2), m; ValueError if not finite."""
    return [Point(x=x, y=y, z=0.0) for x, y in _finite_rows(xy)]


def _marker(ns, marker_id, kind, stamp, lifetime=0.0, frame=FRAME):
    marker = Marker(ns=ns, id=int(marker_id), type=kind, action=Marker.ADD)
    marker.header.frame_id = frame
    marker.header.stamp.sec, marker.header.stamp.nanosec = int(stamp[0]), int(stamp[1])
    sec = math.floor(lifetime)
    marker.lifetime = Duration(sec=int(sec), nanosec=int(round((lifetime - sec) * 1e9)))
    marker.pose.orientation.w = 1.0
    return marker


def _delete_all(ns, stamp):
    marker = _marker(ns, 0, Marker.SPHERE, stamp)
    marker.action = Marker.DELETEALL
    return marker


def _decimate(xy):
    """Return at most MAX_PATH_POINTS rows of (N, 2), evenly spaced, both ends kept."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if xy.shape[0] <= MAX_PATH_POINTS:
        return xy
    rows = np.unique(np.linspace(0, xy.shape[0] - 1, MAX_PATH_POINTS).round().astype(int))
    return xy[rows]


def stick_figure(joints, stamp, lifetime):
    """
    Return the arm as markers of namespace ``arm``.

    Parameters
    ----------
    joints : array_like, shape (n+1, 2)
        Shoulder, elbow(s) and hand positions, m (:meth:`Arm.joint_positions`).
    stamp : (int, int)
        ``(sec, nanosec)`` of the joint state drawn.
    lifetime : float
        s.

    Returns
    -------
    MarkerArray
        Id 0 the links (LINE_STRIP), id 1 the joints and the hand (SPHERE_LIST); the hand is
        the last point of each.

    """
    points = _points(joints)
    links = _marker('arm', 0, Marker.LINE_STRIP, stamp, lifetime)
    links.scale.x = _LINK_WIDTH
    links.color = _colour(_GREY)
    links.points = points
    spheres = _marker('arm', 1, Marker.SPHERE_LIST, stamp, lifetime)
    spheres.scale.x = spheres.scale.y = spheres.scale.z = _JOINT_DIAMETER
    spheres.color = _colour(_JOINT)
    spheres.points = _points(joints)
    return MarkerArray(markers=[links, spheres])


class StickFigure:
    """
    A reusable :func:`stick_figure` message: only the stamp and the points change.

    Building the markers anew costs about 0.5 ms; updating them in place a tenth of that, which
    the simulator pays from its simulation thread.

    Parameters
    ----------
    n : int
        Number of links.
    lifetime : float
        s.

    """

    def __init__(self, n, lifetime):
        self.message = stick_figure(np.zeros((n + 1, 2)), (0, 0), lifetime)
        self._points = [list(m.points) for m in self.message.markers]
        # Offsets of the stamps and the points' x and y in the message's CDR bytes, found
        # from distinct sentinel values: serialized() then writes only those numbers.
        from rclpy.serialization import serialize_message

        probe = stick_figure(np.zeros((n + 1, 2)), (0, 0), lifetime)
        for k, marker in enumerate(probe.markers):
            marker.header.stamp.sec, marker.header.stamp.nanosec = 1_234_567_890 + k, \
                987_654_320 + k
            for i, point in enumerate(marker.points):
                point.x, point.y = _sentinel(k, i, 0), _sentinel(k, i, 1)
        self._template = bytearray(serialize_message(self.message))
        data = bytes(serialize_message(probe))
        self._stamps = [(_offset(data, struct.pack('<i', 1_234_567_890 + k)),
                         _offset(data, struct.pack('<I', 987_654_320 + k)))
                        for k in range(len(probe.markers))]
        self._xy = [[(_offset(data, struct.pack('<d', _sentinel(k, i, 0))),
                      _offset(data, struct.pack('<d', _sentinel(k, i, 1))))
                     for i in range(n + 1)] for k in range(len(probe.markers))]

    def serialized(self, joints, stamp):
        """
        Return the CDR bytes of the message for joints (n+1, 2), m, at ``stamp``.

        The same bytes as serializing :meth:`update`'s message, in a few microseconds instead
        of a third of a millisecond (rclpy's conversion of a MarkerArray).

        Raises
        ------
        ValueError
            If a position is not finite.

        """
        rows = _finite_rows(joints)
        data = bytearray(self._template)
        for (sec_at, nsec_at), points in zip(self._stamps, self._xy):
            struct.pack_into('<i', data, sec_at, int(stamp[0]))
            struct.pack_into('<I', data, nsec_at, int(stamp[1]))
            for (x_at, y_at), (x, y) in zip(points, rows):
                struct.pack_into('<d', data, x_at, x)
                struct.pack_into('<d', data, y_at, y)
        return bytes(data)

    def update(self, joints, stamp):
        """
        Return the message for joint positions (n+1, 2), m, at ``stamp`` (sec, nanosec).

        Raises
        ------
        ValueError
            If a position is not finite.

        """
        rows = _finite_rows(joints)
        for marker, points in zip(self.message.markers, self._points):
            marker.header.stamp.sec, marker.header.stamp.nanosec = int(stamp[0]), int(stamp[1])
            for point, (x, y) in zip(points, rows):
                point.x, point.y = x, y
        return self.message


def _finite_rows(xy):
    """Return positions (m, 2) as lists of floats; ValueError if one is not finite."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(xy)):
        raise ValueError('marker points must be finite')
    return xy.tolist()


def _sentinel(marker, point, axis):
    """Return a double no marker field holds by chance (for locating fields in CDR)."""
    return 1.0e-300 * (1 + marker * 1000 + point * 10 + axis) * math.pi


def _offset(data, pattern):
    """Return the only offset of `pattern` in `data`; ValueError if not exactly one."""
    first = data.find(pattern)
    if first < 0 or data.find(pattern, first + 1) >= 0:
        raise ValueError('cannot locate a field in the serialized stick figure')
    return first


def path_marker(ns, marker_id, hand, stamp, rgba=_EXECUTED, lifetime=0.0):
    """
    Return a hand path as a LINE_STRIP marker (at most :data:`MAX_PATH_POINTS` points).

    Parameters
    ----------
    ns : str
        Namespace (one of :data:`NAMESPACES`).
    marker_id : int
        Id within the namespace.
    hand : array_like, shape (N, 2)
        Hand positions, m.
    stamp : (int, int)
        ``(sec, nanosec)``.
    rgba : sequence of 4 float, optional
        Colour, 0..1.
    lifetime : float, optional
        s; 0 keeps it until replaced.

    Returns
    -------
    visualization_msgs.msg.Marker

    """
    marker = _marker(ns, marker_id, Marker.LINE_STRIP, stamp, lifetime)
    marker.scale.x = _PATH_WIDTH
    marker.color = _colour(rgba)
    marker.points = _points(_decimate(hand))
    return marker


def plan_markers(hand, t, via_times, stamp):
    """
    Return a plan's markers: ``planned_path`` and ``plan_points`` (cleared first).

    Parameters
    ----------
    hand : array_like, shape (N, 2)
        Planned hand path, m.
    t : array_like, shape (N,)
        Its sample times, s.
    via_times : array_like, shape (m,)
        When the plan passes its via points, s (drawn where the path is then).
    stamp : (int, int)
        ``(sec, nanosec)`` of the plan.

    Returns
    -------
    MarkerArray

    """
    hand = np.asarray(hand, dtype=float).reshape(-1, 2)
    t = np.asarray(t, dtype=float)
    markers = [path_marker('planned_path', 0, hand, stamp, _PLANNED),
               _delete_all('plan_points', stamp)]
    via = [[np.interp(tv, t, hand[:, 0]), np.interp(tv, t, hand[:, 1])]
           for tv in np.asarray(via_times, dtype=float)]
    points = [(hand[0], _START), (hand[-1], _GOAL)] + [(p, _VIA) for p in via]
    for k, (xy, rgba) in enumerate(points):
        sphere = _marker('plan_points', k, Marker.SPHERE, stamp)
        point, = _points(xy)
        sphere.pose.position = point
        sphere.scale.x = sphere.scale.y = sphere.scale.z = _POINT_DIAMETER
        sphere.color = _colour(rgba)
        markers.append(sphere)
    return MarkerArray(markers=markers)


def iteration_colour(iteration):
    """Return the RGBA colour of learning iteration `iteration` (0: red, later: to green)."""
    s = 2.0 * (1.0 - _RAMP_RATE ** max(int(iteration), 0))
    k = min(int(s), 1)
    rgb = _RAMP[k] + (s - k) * (_RAMP[k + 1] - _RAMP[k])
    return (*rgb.tolist(), 1.0)


def ilc_iteration_markers(iteration, hand, stamp, first):
    """
    Return the markers of one learning iteration (namespace ``ilc_paths``, id = iteration).

    Parameters
    ----------
    iteration : int
        Iteration number (0: the first command); also the marker's id.
    hand : array_like, shape (N, 2)
        Measured hand path of the iteration's nominal rollout, m.
    stamp : (int, int)
        ``(sec, nanosec)`` of the report.
    first : bool
        The goal's first report: clear the previous goal's paths first (DELETEALL).

    Returns
    -------
    MarkerArray

    """
    markers = [_delete_all('ilc_paths', stamp)] if first else []
    markers.append(path_marker('ilc_paths', iteration, hand, stamp,
                               iteration_colour(iteration)))
    return MarkerArray(markers=markers)


def hand_speed_msg(t, hand, label):
    """
    Return the hand speed along a path as a Float64MultiArray (m/s, one value a sample).

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s (N >= 2).
    hand : array_like, shape (N, 2)
        Hand positions, m.
    label : str
        The dimension's label (what and the sample period).

    Returns
    -------
    std_msgs.msg.Float64MultiArray

    """
    t = np.asarray(t, dtype=float)
    hand = np.asarray(hand, dtype=float).reshape(-1, 2)
    speed = np.linalg.norm(np.gradient(hand, t, axis=0), axis=1) if t.size >= 2 \
        else np.zeros(t.size)
    data = array('d')
    data.frombytes(np.ascontiguousarray(speed, dtype=np.float64).tobytes())
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label=label, size=int(speed.size),
                                          stride=int(speed.size))]
    return msg


def robot_description_msg(urdf):
    """Return the URDF text as the std_msgs/String of ``robot_description``."""
    return String(data=urdf)
