# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
mtc_planner.ros.convert and .cdr without a ROS graph: messages are built directly.

The bulk CDR encoders are checked against rclpy's own serialisation in both directions, by
decoded value (rclpy leaves padding bytes uninitialised, so bytes are never compared).
"""

from dataclasses import replace
import math

from geometry_msgs.msg import Point, PointStamped
from hypothesis import given, HealthCheck, seed, settings, strategies as st
from mtc_planner_msgs.msg import ArmParameters, PlanRequest, PlanResult
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from mtc_planner.core.arm import ArmParams
from mtc_planner.core.planner import plan
from mtc_planner.ros import convert
from mtc_planner.ros.cdr import CdrError, CdrReader, CdrWriter, Field

DEFAULTS = convert.PlannerDefaults()


def _request(**fields):
    """Return a valid PlanRequest (Fig. 3 T4 -> T6) with `fields` overriding it."""
    msg = PlanRequest(request_id='r', model='min-jerk', duration=0.6)
    msg.start.x, msg.start.y = -0.175, 0.3
    msg.goal.x, msg.goal.y = 0.075, 0.3
    for name, value in fields.items():
        obj = msg
        *path, last = name.split('.')
        for part in path:
            obj = getattr(obj, part)
        setattr(obj, last, value)
    return msg


def _outcome(rng, n_points, request_id='req', status=convert.STATUS_SUCCESS, n_via=1):
    arrays = {name: rng.standard_normal((n_points, 2))
              for name in ('q', 'qd', 'qdd', 'z', 'hand')}
    return convert.PlanOutcome(
        request_id=request_id, status=status, message='planned', model='min-torque-change',
        t=np.arange(n_points) * 1e-3, via_times=rng.uniform(0, 1, n_via),
        cost_torque_change=float(rng.uniform(1, 100)), cost_jerk=float(rng.uniform(1, 100)),
        solve_time=1.5e-3, iterations=7, **arrays)


# ============================================================================ CDR layer
@seed(20261213)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(frame_id=st.text(max_size=9), n_points=st.integers(0, 7),
       widths=st.lists(st.integers(0, 3), min_size=4, max_size=4),
       names=st.lists(st.text(max_size=5), max_size=3))
def test_trajectory_encoder_matches_rclpy_both_ways(frame_id, n_points, widths, names):
    rng = np.random.default_rng(n_points * 31 + sum(widths))
    t = np.sort(rng.uniform(0, 5, n_points))
    arrays = [rng.standard_normal((n_points, w)) if w else None for w in widths]
    data = convert.encode_joint_trajectory(t, *arrays, frame_id=frame_id, stamp=(12, 345),
                                           names=names)
    msg = deserialize_message(data, JointTrajectory)
    assert msg.header.frame_id == frame_id and list(msg.joint_names) == names
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345)
    assert len(msg.points) == n_points
    sec, nanosec = convert.stamps_from_seconds(t)
    for k, point in enumerate(msg.points):
        for attr, arr in zip(('positions', 'velocities', 'accelerations', 'effort'), arrays):
            expected = [] if arr is None else arr[k].tolist()
            assert list(getattr(point, attr)) == expected
        assert (point.time_from_start.sec, point.time_from_start.nanosec) == (sec[k],
                                                                              nanosec[k])
    back = convert.decode_joint_trajectory(serialize_message(msg))
    assert back.frame_id == frame_id and back.joint_names == names
    for got, arr in zip((back.positions, back.velocities, back.accelerations, back.effort),
                        arrays):
        if n_points:
            assert np.array_equal(got, arr if arr is not None else np.zeros((n_points, 0)))
    np.testing.assert_allclose(back.t, t, rtol=0, atol=0.6e-9)


def test_decoder_rejects_points_of_differing_lengths_and_truncated_data():
    msg = JointTrajectory(points=[JointTrajectoryPoint(positions=[1.0, 2.0]),
                                  JointTrajectoryPoint(positions=[1.0])])
    data = serialize_message(msg)
    with pytest.raises(CdrError, match='differing member lengths'):
        convert.decode_joint_trajectory(data)
    arrays = convert.trajectory_arrays
    with pytest.raises(ValueError, match=r'points\[\]\.positions'):
        arrays(msg)
    good = convert.encode_joint_trajectory(np.arange(3.0), np.ones((3, 2)))
    with pytest.raises(CdrError, match='truncated|past the end'):
        convert.decode_joint_trajectory(good[:-9])
    with pytest.raises(CdrError, match='encapsulation'):
        CdrReader(b'\x00\x00\x00\x00' + good[4:])


def test_struct_layout_with_a_leading_odd_struct():
    # A struct of size 4 mod 8 that starts at 4 mod 8 ends aligned: the first struct's layout
    # differs from the rest, which the writer handles as a prefix.
    fields = [Field('f8seq', 1), Field('u4')]
    writer = CdrWriter()
    writer.uint8(1)
    cols = [np.arange(5.0)[:, None], np.arange(5, dtype=np.uint32)]
    writer.structs(fields, cols, 5)
    reader = CdrReader(writer.getvalue())
    assert reader.uint8() == 1
    got = reader.structs(['f8seq', 'u4'])
    assert np.array_equal(got[0], cols[0]) and np.array_equal(got[1], cols[1])


def test_stamps_carry_into_seconds():
    sec, nanosec = convert.stamps_from_seconds([0.0, 0.001, 0.9999999999, 2.5])
    assert sec.tolist() == [0, 0, 1, 2] and nanosec.tolist() == [0, 1_000_000, 0, 500_000_000]
    assert convert.stamp_from_seconds(1.25) == (1, 250_000_000)


# ============================================================================ PlanResult
@pytest.mark.parametrize('n_points', [0, 1, 2, 501])
def test_plan_result_round_trips_through_rclpy(n_points):
    rng = np.random.default_rng(n_points)
    outcome = replace(_outcome(rng, n_points), queue_time=0.25, start_stamp=(17, 5_000_000))
    msg = deserialize_message(convert.encode_plan_result(outcome, stamp=(3, 4)), PlanResult)
    assert (msg.request_id, msg.status, msg.message, msg.model) == (
        'req', 0, 'planned', 'min-torque-change')
    assert (msg.stamp.sec, msg.stamp.nanosec) == (3, 4)
    assert (msg.start_stamp.sec, msg.start_stamp.nanosec) == (17, 5_000_000)
    assert list(msg.joint_names) == ['shoulder', 'elbow']
    assert (msg.cost_torque_change, msg.cost_jerk, msg.iterations, msg.queue_time) == (
        outcome.cost_torque_change, outcome.cost_jerk, 7, 0.25)
    # Flat and sample-major: positions[k * n + j] is joint j at time[k].
    assert list(msg.time) == outcome.t.tolist()
    assert list(msg.positions) == outcome.q.reshape(-1).tolist()
    assert list(msg.torques) == outcome.z.reshape(-1).tolist()
    assert list(msg.hand_path) == outcome.hand.reshape(-1).tolist()
    assert list(msg.via_times) == outcome.via_times.tolist()
    assert convert.plan_result_stamp(serialize_message(msg)) == (3, 4)
    for via_objects in (convert.outcome_from_msg(msg),
                        convert.decode_plan_result(serialize_message(msg)),
                        convert.decode_plan_result(serialize_message(
                            convert.plan_result_msg(outcome, stamp=(3, 4))))):
        for name in ('t', 'q', 'qd', 'qdd', 'z', 'hand', 'via_times'):
            assert np.array_equal(getattr(via_objects, name), getattr(outcome, name)), name
        assert via_objects.iterations == 7 and via_objects.request_id == 'req'
        assert via_objects.start_stamp == (17, 5_000_000) and via_objects.queue_time == 0.25


def test_plan_result_of_a_three_link_plan_names_three_joints():
    rng = np.random.default_rng(5)
    count = 4
    outcome = replace(_outcome(rng, count), q=rng.normal(size=(count, 3)),
                      qd=rng.normal(size=(count, 3)), qdd=rng.normal(size=(count, 3)),
                      z=rng.normal(size=(count, 3)))
    msg = deserialize_message(convert.encode_plan_result(outcome), PlanResult)
    assert list(msg.joint_names) == ['shoulder', 'elbow', 'wrist']
    assert np.array_equal(convert.outcome_from_msg(msg).z, outcome.z)
    assert convert.joint_names(5) == ('shoulder', 'elbow', 'wrist', 'joint4', 'joint5')


def test_plan_result_with_arrays_of_the_wrong_length_is_rejected():
    outcome = _outcome(np.random.default_rng(2), 3)
    msg = convert.plan_result_msg(outcome)
    msg.velocities = msg.velocities[:-1]
    with pytest.raises(CdrError, match='velocities'):
        convert.decode_plan_result(serialize_message(msg))
    msg = convert.plan_result_msg(outcome)
    msg.hand_path = msg.hand_path[:3]
    with pytest.raises(CdrError, match='hand_path'):
        convert.outcome_from_msg(msg)


def test_plan_result_of_an_error_has_no_trajectory():
    outcome = convert.PlanOutcome.failure('bad', convert.STATUS_UNREACHABLE, 'goal is far')
    for msg in (deserialize_message(convert.encode_plan_result(outcome), PlanResult),
                convert.plan_result_msg(outcome)):
        assert msg.status == PlanResult.STATUS_UNREACHABLE and msg.message == 'goal is far'
        assert not msg.time and not msg.positions and not msg.hand_path
    assert convert.decode_plan_result(convert.encode_plan_result(outcome)).t.size == 0


def test_status_codes_match_the_message_definition():
    assert (convert.STATUS_SUCCESS, convert.STATUS_INVALID_REQUEST, convert.STATUS_UNREACHABLE,
            convert.STATUS_NOT_CONVERGED, convert.STATUS_INTERNAL_ERROR,
            convert.STATUS_CANCELLED, convert.STATUS_SUPERSEDED) == (
        PlanResult.STATUS_SUCCESS, PlanResult.STATUS_INVALID_REQUEST,
        PlanResult.STATUS_UNREACHABLE, PlanResult.STATUS_NOT_CONVERGED,
        PlanResult.STATUS_INTERNAL_ERROR, PlanResult.STATUS_CANCELLED,
        PlanResult.STATUS_SUPERSEDED)
    assert set(convert.MODELS) == {PlanRequest.MODEL_MIN_JERK, PlanRequest.MODEL_MIN_TORQUE_CHANGE}


@pytest.mark.parametrize('field', ['q', 'z', 'hand', 't', 'cost_jerk'])
def test_non_finite_outcome_becomes_an_internal_error_without_arrays(field):
    outcome = _outcome(np.random.default_rng(3), 5)
    value = getattr(outcome, field)
    if isinstance(value, np.ndarray):
        value = value.copy()
        value.flat[2] = np.nan
    else:
        value = math.inf
    bad = convert.PlanOutcome(**{**outcome.__dict__, field: value})
    checked = bad.checked()
    assert checked.status == convert.STATUS_INTERNAL_ERROR and field in checked.message
    assert checked.t.size == 0 and checked.non_finite_field() is None
    assert outcome.checked() is outcome


def test_outcome_from_a_core_plan():
    spec = convert.plan_spec_from_request(_request(), DEFAULTS)
    result = plan(spec.problem, model='min-jerk')
    outcome = convert.PlanOutcome.from_result('r', result)
    assert outcome.ok and outcome.model == 'min-jerk'
    assert np.array_equal(outcome.q, result.joint_positions)
    assert np.array_equal(outcome.z, result.torques)
    assert np.array_equal(outcome.hand, result.hand)
    assert outcome.cost_jerk == result.cost_jerk and outcome.iterations == result.nit
    np.testing.assert_allclose(outcome.hand[[0, -1]], [[-0.175, 0.3], [0.075, 0.3]],
                               atol=1e-12)


# ============================================================================ requests
def test_a_valid_request_becomes_the_problem_it_describes():
    msg = _request(model='', duration=0.0, sample_period=0.0, spring_stiffness=70.0,
                   payload_mass=0.5, elbow='negative', method='shooting')
    msg.spring_anchor.x, msg.spring_anchor.y = 0.0, 0.2
    msg.gravity.x, msg.gravity.y, msg.gravity.z = 0.0, 9.81, 123.0
    msg.via_points = [Point(x=-0.05, y=0.35, z=float('nan'))]
    spec = convert.plan_spec_from_request(msg, DEFAULTS)
    p = spec.problem
    assert (spec.model, spec.method, spec.request_id) == ('min-torque-change', 'shooting', 'r')
    assert (p.duration, p.dt, p.elbow) == (DEFAULTS.duration, DEFAULTS.sample_period,
                                           'negative')
    assert p.arm.gravity.tolist() == [0.0, 9.81] and p.arm.payload_mass == 0.5
    assert p.arm.hand_force.stiffness == 70.0
    assert p.arm.hand_force.anchor.tolist() == [0.0, 0.2]
    assert p.via.tolist() == [[-0.05, 0.35]] and p.arm.params == ArmParams.uno1989()
    assert p.hand_start.tolist() == pytest.approx([-0.175, 0.3], abs=1e-12)


def test_request_arm_parameters_replace_the_default_arm():
    arm = ArmParameters(mass=[1.0, 1.2], length=[0.3, 0.33], com=[0.12, 0.14],
                        inertia=[0.07, 0.09], viscosity=[0.1, 0.1])
    spec = convert.plan_spec_from_request(_request(arm=arm), DEFAULTS)
    assert spec.problem.arm.params.length.tolist() == [0.3, 0.33]


def test_goal_from_the_current_posture():
    q0 = np.array([0.5, 1.7])
    spec = convert.plan_spec_from_request(_request(**{'start.x': math.nan}), DEFAULTS,
                                          start_joints=q0)
    assert spec.problem.q0.tolist() == q0.tolist()


NAN = float('nan')
BAD_REQUESTS = [
    ({'goal.x': NAN}, convert.STATUS_INVALID_REQUEST, 'goal.x must be finite'),
    ({'start.y': math.inf}, convert.STATUS_INVALID_REQUEST, 'start.y must be finite'),
    ({'duration': -1.0}, convert.STATUS_INVALID_REQUEST, 'duration must be positive'),
    ({'duration': NAN}, convert.STATUS_INVALID_REQUEST, 'duration must be finite'),
    ({'duration': 1e6}, convert.STATUS_INVALID_REQUEST, 'duration must be at most'),
    ({'model': 'min-snap'}, convert.STATUS_INVALID_REQUEST, "model must be one of.*'min-snap'"),
    ({'elbow': 'up'}, convert.STATUS_INVALID_REQUEST, 'elbow must be'),
    ({'goal.x': 0.9}, convert.STATUS_UNREACHABLE, r'goal \(0.9, 0.3\) m is unreachable'),
    ({'start.x': 0.0, 'start.y': 0.05}, convert.STATUS_UNREACHABLE, 'start .* is unreachable'),
    ({'goal.x': -0.175}, convert.STATUS_INVALID_REQUEST, 'goal equals start'),
    ({'spring_stiffness': -70.0}, convert.STATUS_INVALID_REQUEST, 'spring_stiffness must be'),
    ({'payload_mass': -0.1}, convert.STATUS_INVALID_REQUEST, 'payload_mass must be >= 0'),
    ({'gravity.y': math.inf}, convert.STATUS_INVALID_REQUEST, 'gravity.y must be finite'),
    ({'sample_period': -1e-3}, convert.STATUS_INVALID_REQUEST, 'sample_period must be positive'),
    ({'sample_period': 2.0}, convert.STATUS_INVALID_REQUEST, 'must not exceed the duration'),
    ({'sample_period': 1e-12}, convert.STATUS_INVALID_REQUEST, 'would make 6e.* samples'),
    ({'arm': ArmParameters(mass=[1.0])}, convert.STATUS_INVALID_REQUEST,
     'arm.mass must have 2 entries'),
    ({'arm': ArmParameters(mass=[-1.0, 1.1], length=[0.25, 0.35], com=[0.11, 0.15],
                           inertia=[0.065, 0.1], viscosity=[0.08, 0.08])},
     convert.STATUS_INVALID_REQUEST, 'arm.mass must be >= 0'),
    ({'arm': ArmParameters(mass=[0.9, 1.1], length=[0.0, 0.35], com=[0.11, 0.15],
                           inertia=[0.065, 0.1], viscosity=[0.08, 0.08])},
     convert.STATUS_INVALID_REQUEST, 'arm.length must be positive'),
    ({'arm': ArmParameters(mass=[0.9, 1.1], length=[0.25, 0.35], com=[0.11, 0.15],
                           inertia=[0.001, 0.1], viscosity=[0.08, 0.08])},
     convert.STATUS_INVALID_REQUEST, 'arm.inertia'),
]


@pytest.mark.parametrize('fields, status, message', BAD_REQUESTS,
                         ids=[next(iter(f)) for f, _, _ in BAD_REQUESTS])
def test_a_bad_request_gets_its_status_and_a_message_naming_the_field(fields, status, message):
    with pytest.raises(convert.RequestError, match=message) as info:
        convert.plan_spec_from_request(_request(**fields), DEFAULTS)
    assert info.value.status == status


def test_via_points_are_checked_by_index():
    msg = _request(via_points=[Point(x=-0.05, y=0.35), Point(x=0.7, y=0.0)])
    with pytest.raises(convert.RequestError, match=r'via_points\[1\]') as info:
        convert.plan_spec_from_request(msg, DEFAULTS)
    assert info.value.status == convert.STATUS_UNREACHABLE
    msg = _request(via_points=[Point(x=-0.175, y=0.3)])
    with pytest.raises(convert.RequestError, match='coincides with the start') as info:
        convert.plan_spec_from_request(msg, DEFAULTS)
    assert info.value.status == convert.STATUS_INVALID_REQUEST


# ============================================================================ arm state
def test_joint_state_arrays_follow_the_names():
    msg = JointState(name=['elbow', 'shoulder'], position=[2.0, 1.0], velocity=[4.0, 3.0])
    q, qd, z = convert.joint_state_arrays(msg)
    assert q.tolist() == [1.0, 2.0] and qd.tolist() == [3.0, 4.0] and z is None
    unnamed = convert.joint_state_msg([1.0, 2.0], [0.0, 0.0], [5.0, 6.0], stamp=(1, 2))
    unnamed.name = []
    assert convert.joint_state_arrays(unnamed, require=('effort',))[2].tolist() == [5.0, 6.0]
    with pytest.raises(ValueError, match='name must include'):
        convert.joint_state_arrays(JointState(name=['a', 'b'], position=[1.0, 2.0]))
    with pytest.raises(ValueError, match='position must have 2'):
        convert.joint_state_arrays(JointState(name=['shoulder', 'elbow'], position=[1.0]))
    with pytest.raises(ValueError, match='effort must not be empty'):
        convert.joint_state_arrays(msg, require=('effort',))
    with pytest.raises(ValueError, match='position must be finite'):
        convert.joint_state_arrays(JointState(position=[NAN, 1.0]))


@pytest.mark.parametrize('frame_id', ['', 'r', 'rollout-17'])
def test_batch_encoders_match_rclpy(frame_id):
    rng = np.random.default_rng(len(frame_id))
    count = 7
    stamps = 10_000_000_000 + np.arange(count, dtype=np.int64) * 1_000_000
    sec, nanosec = stamps // 1_000_000_000, stamps % 1_000_000_000
    x = rng.standard_normal((count, 6))
    hand = rng.standard_normal((count, 2))
    states = convert.JointStateEncoder(frame_id).encode_block(sec, nanosec, x[:, :2],
                                                              x[:, 2:4], x[:, 4:])
    points = convert.PointStampedEncoder(frame_id).encode_block(sec, nanosec, hand)
    clocks = convert.ClockEncoder().encode_block(sec, nanosec)
    for k in range(count):
        js = deserialize_message(states[k], JointState)
        assert js.header.frame_id == frame_id and list(js.name) == ['shoulder', 'elbow']
        assert (js.header.stamp.sec, js.header.stamp.nanosec) == (sec[k], nanosec[k])
        assert list(js.position) + list(js.velocity) + list(js.effort) == \
            x[k, :2].tolist() + x[k, 2:4].tolist() + x[k, 4:].tolist()
        ps = deserialize_message(points[k], PointStamped)
        assert (ps.point.x, ps.point.y, ps.point.z) == (hand[k, 0], hand[k, 1], 0.0)
        assert ps.header.frame_id == frame_id
        clock = deserialize_message(clocks[k], Clock).clock
        assert (clock.sec, clock.nanosec) == (sec[k], nanosec[k])
