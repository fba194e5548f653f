# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Marker and hand-speed messages built from arrays (no ROS graph)."""

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import Marker, MarkerArray

from mtc_planner.core.arm import Arm
from mtc_planner.ros import markers


def _xy(marker):
    return np.array([[p.x, p.y, p.z] for p in marker.points])


def _check_common(array):
    for marker in array.markers:
        assert marker.header.frame_id == markers.FRAME
        assert marker.ns in markers.NAMESPACES
        assert marker.pose.orientation.w == 1.0
        assert np.all(np.isfinite(_xy(marker))) if marker.points else True


def test_stick_figure_runs_through_the_joints_to_the_hand():
    arm = Arm()
    q = np.array([0.5, 1.7])
    array = markers.stick_figure(arm.joint_positions(q), (12, 345), 1.5)
    _check_common(array)
    links, spheres = array.markers
    assert (links.ns, links.id, links.type) == ('arm', 0, Marker.LINE_STRIP)
    assert (spheres.ns, spheres.id, spheres.type) == ('arm', 1, Marker.SPHERE_LIST)
    for marker in array.markers:
        assert (marker.header.stamp.sec, marker.header.stamp.nanosec) == (12, 345)
        assert (marker.lifetime.sec, marker.lifetime.nanosec) == (1, 500_000_000)
        np.testing.assert_array_equal(_xy(marker)[:, 2], 0.0)
    np.testing.assert_allclose(_xy(links)[-1, :2], arm.forward_kinematics(q), atol=1e-15)
    np.testing.assert_array_equal(_xy(links)[0], 0.0)
    # A round trip through CDR keeps everything (what the recorder stores).
    back = deserialize_message(serialize_message(array), MarkerArray)
    np.testing.assert_array_equal(_xy(back.markers[0]), _xy(links))


def test_figure_lifetime_spans_several_periods():
    assert markers.figure_lifetime(30.0) == 1.0
    assert markers.figure_lifetime(1.0) == 5.0


def test_paths_are_decimated_evenly_with_both_ends():
    t = np.linspace(0.0, 10.0, 10_001)
    hand = np.column_stack([np.cos(t), np.sin(t)])
    marker = markers.path_marker('executed_path', 0, hand, (0, 0))
    xy = _xy(marker)[:, :2]
    assert xy.shape[0] == markers.MAX_PATH_POINTS
    np.testing.assert_array_equal(xy[0], hand[0])
    np.testing.assert_array_equal(xy[-1], hand[-1])
    short = markers.path_marker('executed_path', 0, hand[:50], (0, 0))
    np.testing.assert_array_equal(_xy(short)[:, :2], hand[:50])


def test_plan_markers_clear_their_points_then_draw_start_goal_and_vias():
    t = np.linspace(0.0, 1.0, 1001)
    hand = np.column_stack([0.1 * t, 0.3 + 0.1 * t ** 2])
    array = markers.plan_markers(hand, t, [0.25, 0.5], (3, 0))
    _check_common(array)
    path, clear, *points = array.markers
    assert (path.ns, path.id) == ('planned_path', 0)
    assert (clear.ns, clear.action) == ('plan_points', Marker.DELETEALL)
    assert [p.id for p in points] == [0, 1, 2, 3]
    positions = np.array([[p.pose.position.x, p.pose.position.y] for p in points])
    np.testing.assert_allclose(positions, [hand[0], hand[-1], [0.025, 0.30625],
                                           [0.05, 0.325]], atol=1e-15)
    for marker in array.markers:
        assert (marker.lifetime.sec, marker.lifetime.nanosec) == (0, 0)


def test_bad_coordinates_are_refused():
    with pytest.raises(ValueError, match='finite'):
        markers.path_marker('planned_path', 0, [[0.0, math.nan], [1.0, 1.0]], (0, 0))


def test_iteration_colours_go_from_red_to_green_and_only_the_first_clears():
    colours = np.array([markers.iteration_colour(k) for k in range(12)])
    assert len({tuple(c) for c in colours}) == len(colours)      # one colour each
    assert colours[0, 0] > 0.8 and colours[0, 1] < 0.2           # red
    assert colours[-1, 1] > 0.6 and colours[-1, 0] < 0.2         # green
    assert np.all((0 <= colours) & (colours <= 1))
    hand = np.zeros((5, 2))
    first = markers.ilc_iteration_markers(0, hand, (0, 0), first=True)
    later = markers.ilc_iteration_markers(3, hand, (0, 0), first=False)
    assert [m.action for m in first.markers] == [Marker.DELETEALL, Marker.ADD]
    assert [(m.ns, m.id) for m in later.markers] == [('ilc_paths', 3)]


def test_hand_speed_of_a_circle_at_constant_angular_rate():
    # Analytic: radius 0.2 m at 3 rad/s is 0.6 m/s throughout.
    t = np.linspace(0.0, 1.0, 1001)
    hand = 0.2 * np.column_stack([np.cos(3 * t), np.sin(3 * t)])
    msg = markers.hand_speed_msg(t, hand, 'speed, m/s, every 0.001 s')
    speed = np.asarray(msg.data)
    assert speed.shape == (1001,)
    np.testing.assert_allclose(speed[1:-1], 0.6, rtol=2e-6)
    np.testing.assert_allclose(speed[[0, -1]], 0.6, rtol=2e-3)   # one-sided at the ends
    assert msg.layout.dim[0].size == 1001
    assert msg.layout.dim[0].label.startswith('speed')


def test_reused_stick_figure_equals_a_new_one():
    arm = Arm()
    figure = markers.StickFigure(2, 1.0)
    for q, stamp in (([0.5, 1.7], (1, 2)), ([-0.3, 2.2], (3, 4))):
        joints = arm.joint_positions(np.array(q))
        fresh = markers.stick_figure(joints, stamp, 1.0)
        assert serialize_message(figure.update(joints, stamp)) == serialize_message(fresh)
        # The patched bytes decode to the fresh message's values.
        back = deserialize_message(figure.serialized(joints, stamp), MarkerArray)
        for ours, theirs in zip(back.markers, fresh.markers):
            np.testing.assert_array_equal(_xy(ours), _xy(theirs))
            assert (ours.header.stamp.sec, ours.header.stamp.nanosec) == stamp
            assert (ours.ns, ours.id, ours.type, ours.lifetime.sec) == \
                (theirs.ns, theirs.id, theirs.type, theirs.lifetime.sec)
    for bad in (figure.update, figure.serialized):
        with pytest.raises(ValueError, match='finite'):
            bad([[0.0, 0.0], [math.inf, 0.0], [0.0, 0.0]], (0, 0))
