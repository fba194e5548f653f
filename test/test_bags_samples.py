# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""The committed sample recordings of ``bags/`` (made by ``tools/make_sample_bags.py``)."""

import functools
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mtc_planner_msgs.msg import IlcIteration, PlanResult
import numpy as np
import pytest
import yaml

from mtc_planner.bag import reader
from mtc_planner.core.targets import MOVEMENTS

BAGS = Path(__file__).resolve().parent.parent / 'bags'
#: What a viewer draws (issue 18): the robot model, markers, hand speeds.
VIEWER_TOPICS = {'/robot_description', '/plan_markers', '/planned_hand_speed'}
PLAN_TOPICS = {'/plan_request', '/plan_result', '/planned_trajectory'} | VIEWER_TOPICS
#: Recording name -> (movement, topics that must hold messages).
SAMPLES = {
    'free_learned': ('fig3b', {'/ilc_goal', '/ilc_iteration', '/learned_trajectory',
                               '/plan_result', '/planned_trajectory', '/rollout_status',
                               '/executed_trajectory', '/arm_markers', '/ilc_markers',
                               '/executed_hand_speed'} | VIEWER_TOPICS),
    'via_point_plan': ('fig5b', PLAN_TOPICS),
    'spring_plan': ('fig6c', PLAN_TOPICS),
}
MAX_BYTES = 2 * 1024 * 1024


def _mcap(name):
    return BAGS / name / f'{name}_0.mcap'


@functools.lru_cache(maxsize=None)
def _decoded(name):
    """Return {topic: [decoded message, ...]} read with mcap-ros2-support directly."""
    got = {}
    with open(_mcap(name), 'rb') as stream:
        for _, channel, _, message in make_reader(
                stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            got.setdefault(channel.topic, []).append(message)
    return got


@pytest.mark.parametrize('name', sorted(SAMPLES))
def test_sample_opens_with_both_readers_and_agrees_with_metadata(name):
    folder = BAGS / name
    assert sum(p.stat().st_size for p in folder.iterdir()) < MAX_BYTES
    _, topics = SAMPLES[name]
    decoded = _decoded(name)
    ours = {}
    for message in reader.iter_messages(folder):
        assert message.message is not None, message.topic
        ours[message.topic] = ours.get(message.topic, 0) + 1
    assert topics <= {t for t, n in ours.items() if n > 0}
    assert ours == {topic: len(messages) for topic, messages in decoded.items()}

    with open(_mcap(name), 'rb') as stream:
        summary = make_reader(stream).get_summary()
    in_mcap = {summary.channels[c].topic: n
               for c, n in summary.statistics.channel_message_counts.items()}
    with open(folder / 'metadata.yaml', encoding='utf-8') as f:
        info = yaml.safe_load(f)['rosbag2_bagfile_information']
    in_yaml = {t['topic_metadata']['name']: t['message_count']
               for t in info['topics_with_message_count']}
    assert {t: n for t, n in in_yaml.items() if n} == ours
    assert {t: n for t, n in in_mcap.items() if n} == ours
    assert info['message_count'] == sum(ours.values())
    assert info['relative_file_paths'] == [_mcap(name).name]


@pytest.mark.parametrize('name', sorted(SAMPLES))
def test_sample_plans_succeed_for_the_movement(name):
    movement = MOVEMENTS[SAMPLES[name][0]]
    results = _decoded(name)['/plan_result']
    expected = {'min-torque-change'}
    if name != 'free_learned':
        expected.add('min-jerk')
    assert {r.model for r in results} == expected
    for result in results:
        assert result.status == PlanResult.STATUS_SUCCESS, result.message
        hand = np.reshape(result.hand_path, (-1, 2))
        assert np.linalg.norm(hand[0] - movement.start) < 1e-6
        assert np.linalg.norm(hand[-1] - movement.goal) < 1e-6


def test_via_point_torque_change_plan_passes_the_via_point():
    movement = MOVEMENTS['fig5b']
    result, = [r for r in _decoded('via_point_plan')['/plan_result']
               if r.model == 'min-torque-change']
    t = np.asarray(result.time)
    hand = np.reshape(result.hand_path, (-1, 2))
    via = np.asarray(movement.via[0])
    assert len(result.via_times) == 1 and 0.0 < result.via_times[0] < t[-1]
    at_via_time = np.array([np.interp(result.via_times[0], t, hand[:, i]) for i in range(2)])
    assert np.linalg.norm(at_via_time - via) < 1e-3
    assert np.min(np.linalg.norm(hand - via, axis=1)) < 1e-3


def test_learned_movement_reaches_the_goal():
    decoded = _decoded('free_learned')
    goal, = decoded['/ilc_goal']
    iterations = [i for i in decoded['/ilc_iteration'] if i.goal_id == goal.request_id]
    final = iterations[-1]
    assert final.state == IlcIteration.STATE_CONVERGED, final.message
    assert final.terminal_position_error < 1e-4
    learned, = decoded['/learned_trajectory']
    assert learned.header.frame_id == goal.request_id


@pytest.mark.parametrize('name', sorted(SAMPLES))
def test_sample_markers_are_in_the_shoulder_frame_with_known_namespaces(name):
    from mtc_planner.ros import markers

    decoded = _decoded(name)
    count = 0
    for topic in ('/arm_markers', '/plan_markers', '/ilc_markers'):
        for array in decoded.get(topic, []):
            for marker in array.markers:
                assert marker.header.frame_id == markers.FRAME
                assert marker.ns in markers.NAMESPACES
                assert all(np.isfinite([p.x, p.y, p.z]).all() for p in marker.points)
                count += 1
    assert count > 0
    (description,) = decoded['/robot_description']
    assert '<link name="shoulder" />' in description.data
