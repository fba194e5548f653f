# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""``mtc-bag info``, ``export`` and ``plot`` on bags written with the project's writer."""

import csv
import io
import json
from pathlib import Path

from geometry_msgs.msg import Point, PointStamped
from mtc_planner_msgs.msg import IlcIteration, PlanResult
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from mtc_planner.bag.writer import BagWriter
from mtc_planner.cli import bag as bag_cli

T0 = 1_790_000_000_000_000_000
START, GOAL, DURATION = np.array([0.1, 0.25]), np.array([-0.15, 0.45]), 0.8  # m, m, s


def minimum_jerk(t):
    """Return the straight minimum-jerk hand path at times t (s): positions, shape (N, 2)."""
    tau = np.clip(t / DURATION, 0.0, 1.0)[:, None]
    return START + (GOAL - START) * (10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5)


def write_run(directory, name='run'):
    """Write a plan, two executed movements and a learning curve; return the bag path."""
    rng = np.random.default_rng(5)
    t_plan = np.linspace(0.0, DURATION, 81)
    path = minimum_jerk(t_plan)
    plan = PlanResult(request_id='reach', status=PlanResult.STATUS_SUCCESS, model='min-jerk',
                      joint_names=['shoulder', 'elbow'], time=t_plan.tolist(),
                      hand_path=path.reshape(-1).tolist())
    failed = PlanResult(request_id='far', status=PlanResult.STATUS_UNREACHABLE,
                        message='goal is outside the workspace')
    with BagWriter(directory, name) as bag:
        bag.add_topic('/plan_result', 'mtc_planner_msgs/msg/PlanResult')
        bag.add_topic('/hand_position', 'geometry_msgs/msg/PointStamped')
        bag.add_topic('/ilc_iteration', 'mtc_planner_msgs/msg/IlcIteration')
        bag.write('/plan_result', serialize_message(plan), T0)
        bag.write('/plan_result', serialize_message(failed), T0 + 1000)
        stamp = T0 + 10_000_000
        for movement in range(2):
            for t in np.arange(0.0, DURATION + 1e-9, 0.01):
                x, y = minimum_jerk(np.array([t]))[0] + rng.normal(scale=1e-5, size=2)
                message = PointStamped(point=Point(x=x, y=y))
                message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp, 10 ** 9)
                bag.write('/hand_position', serialize_message(message), stamp)
                stamp += 10_000_000
            stamp += 2_000_000_000  # a pause between the movements
        for iteration in range(6):
            bag.write('/ilc_iteration', serialize_message(IlcIteration(
                goal_id='reach', iteration=iteration,
                terminal_position_error=0.02 * 0.3 ** iteration)), stamp + iteration)
    return Path(bag.path)


@pytest.fixture
def run(tmp_path):
    return write_run(tmp_path)


def test_info_lists_topics_counts_and_times(run, capsys):
    assert bag_cli.main(['info', str(run)]) == 0
    text = capsys.readouterr().out
    assert 'Files:             run_0.mcap' in text
    assert 'Storage id:        mcap' in text
    assert 'Messages:          170' in text
    assert 'Topic: /hand_position | Type: geometry_msgs/msg/PointStamped | Count: 162 | ' \
        'Serialization Format: cdr' in text
    assert 'Topic: /plan_result | Type: mtc_planner_msgs/msg/PlanResult | Count: 2' in text
    assert f'({T0 // 10 ** 9}.000000000)' in text
    assert 'Complete' not in text


def test_info_of_a_truncated_file_says_so(run, tmp_path, capsys):
    data = (run / 'run_0.mcap').read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:len(data) // 2])
    assert bag_cli.main(['info', str(cut)]) == 0
    assert 'Complete:          no' in capsys.readouterr().out


def test_export_writes_one_row_per_message(run, tmp_path):
    out = tmp_path / 'hand.csv'
    assert bag_cli.main(['export', str(run), '--topic', 'hand_position', '--csv', str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 162
    assert list(rows[0])[:2] == ['log_time', 'publish_time']
    first = minimum_jerk(np.array([0.0]))[0]
    assert float(rows[0]['point.x']) == pytest.approx(first[0], abs=1e-4)
    assert int(rows[1]['log_time']) - int(rows[0]['log_time']) == 10_000_000


def test_export_of_ragged_arrays_uses_json(run):
    stream = io.StringIO()
    assert bag_cli.export_csv(run, '/plan_result', stream) == 2
    rows = list(csv.DictReader(io.StringIO(stream.getvalue())))
    assert [r['request_id'] for r in rows] == ['reach', 'far']
    assert len(json.loads(rows[0]['hand_path'])) == 2 * 81
    assert json.loads(rows[1]['hand_path']) == []
    assert rows[1]['message'] == 'goal is outside the workspace'


def test_export_of_a_missing_topic_fails_cleanly(run, tmp_path, capsys):
    assert bag_cli.main(['export', str(run), '--topic', 'nope', '--csv',
                         str(tmp_path / 'x.csv')]) == 1
    assert '/nope' in capsys.readouterr().err


def test_plot_draws_plans_movements_and_learning(run, tmp_path):
    out = tmp_path / 'run.png'
    drawn = bag_cli.plot(run, out)
    assert drawn == {'planned': 1, 'executed': 2, 'ilc': 1}
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_planned_speed_is_the_minimum_jerk_bell(run):
    bag = bag_cli.read_bag(run)
    [(label, t, x, y)] = bag_cli._planned_paths(bag)
    speed = bag_cli._speed(t, x, y)
    distance = np.linalg.norm(GOAL - START)
    # Peak of the minimum-jerk speed profile: 1.875 D / T at the midpoint.
    assert label == 'planned reach'
    assert speed.max() == pytest.approx(1.875 * distance / DURATION, rel=2e-3)
    assert t[np.argmax(speed)] == pytest.approx(DURATION / 2, abs=0.011)
    movements = bag_cli._executed_paths(bag)
    assert [len(m[1]) for m in movements] == [81, 81]
    assert movements[1][1][0] == 0.0


def test_plot_without_the_topics_still_writes_a_figure(tmp_path):
    with BagWriter(tmp_path, 'other') as bag:
        bag.add_topic('/chatter', 'std_msgs/msg/String')
        bag.write('/chatter', serialize_message(String(data='hi')), T0)
    out = tmp_path / 'empty.png'
    assert bag_cli.main(['plot', bag.path, '--out', str(out)]) == 0
    assert out.stat().st_size > 1000
