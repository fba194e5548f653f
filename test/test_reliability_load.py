# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The soak of ``make soak`` (bench/soak.py), scaled down: the same checks on fewer requests.

200 requests from 4 client processes at once, each answered exactly once with its own
trajectory, the planner's memory flat after a warm-up round; the simulator at 1 kHz for 3 s
of simulated time (3,001 samples; the soak plays 600 s) with the recorder on, every sample of
the rollout in the recording once. The simulator runs in real time, so each simulated second
is a second of the test. The sequence check itself is tested on recordings with samples
removed and repeated.
"""

from pathlib import Path
import sys

import numpy as np
import pytest

from mtc_planner.bag.writer import BagWriter
from mtc_planner.ros import convert

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'bench'))
import soak  # noqa: E402  (bench/ is not a package on the test path)

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_requests_from_four_clients_all_answered_once(tmp_path, ros_env):
    # 2,400 at once: more than a history of 1000 holds while the planner solves (with
    # plan_request's depth at 1000 this lost requests), fewer than max_queue.
    report = soak.request_run(requests=2400, clients=4, warmup=40, timeout=120.0,
                              workdir=tmp_path, env=ros_env)
    assert report['answered'] == report['requests'] == 2400, report
    assert report['lost'] == report['duplicated'] == report['wrong'] == 0, report
    assert report['planner_rss_kib']['growth'] <= 0.10, report
    assert report['ok'] and report['planner_exit_code'] == 0, report


def test_simulator_at_1khz_recorded_without_a_dropped_sample(tmp_path, ros_env):
    report = soak.simulator_run(sim_seconds=3.0, rate=1000.0, workdir=tmp_path, env=ros_env)
    assert report['samples_sent'] == 3001, report
    assert report['recorded'] == 3001 and report['dropped'] == 0, report
    assert report['duplicated'] == report['out_of_order'] == report['gaps'] == 0, report
    assert report['ok'], report


def _bag(folder, stamps_ms, frame='soak'):
    """Write a joint_states-only bag ``folder/bag`` holding one message per stamp (ms)."""
    encoder = convert.JointStateEncoder(frame)
    with BagWriter(folder, 'bag') as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        for ms in stamps_ms:
            data = encoder.encode_block(np.array([ms // 1000], dtype=np.int32),
                                        np.array([(ms % 1000) * 1_000_000], dtype=np.uint32),
                                        np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)))[0]
            writer.write('/joint_states', data, ms * 1_000_000)


@pytest.mark.parametrize('stamps, ok, dropped', [
    (list(range(100)), True, 0),
    ([k for k in range(100) if k != 40], False, 1),
    (list(range(1, 100)), False, 1),
    (list(range(50)) + [49] + list(range(50, 100)), False, 0),
], ids=['complete', 'one-missing', 'first-missing', 'one-repeated'])
def test_sequence_check_finds_missing_and_repeated_samples(tmp_path, stamps, ok, dropped):
    _bag(tmp_path, stamps)
    check = soak.check_recording(tmp_path / 'bag', 'soak', samples=100, rate=1000.0)
    assert check['ok'] is ok and check['dropped'] == dropped, check
