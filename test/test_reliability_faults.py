# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Faults of a running system: a planner killed and restarted, an unwritable recording, signals.

Covered elsewhere, not repeated here: a solve stopped at its iteration limit is answered not
converged with its best iterate (test_reliability_input.py in-process,
test_ros_planner.py through the node); the recorder killed with SIGKILL leaves a file that
reads back, losing at most the open chunk (test_bag_recorder.py); ``mtc-demo`` interrupted
while its children start (test_ros_demo.py, which this module complements with an interrupt
in the middle of a run, checked on the process table rather than on the demo's own summary).

``mtc-request`` runs as its ``main`` in the test process: the same code as the console
script, without a new interpreter's start-up (about 2 s, most of it imports) for each of its
three runs.
"""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from mtc_planner_msgs.msg import PlanRequest, RecorderStatus
from mtc_planner_msgs.srv import ComputePlan
import pytest
from sensor_msgs.msg import JointState

from mtc_planner.cli import request as request_cli
from mtc_planner.ros import dds_env
from reliability import request

pytestmark = pytest.mark.ros

# A cold numba cache makes the planner's start take minutes (its kernels compile first).
STARTUP = 300.0
MOVE = ['--model', 'min-jerk', '--start', '-0.175', '0.3', '--goal', '0.075', '0.3',
        '--duration', '0.6']


def _mtc_request(capsys, out, request_id, timeout):
    """Run mtc-request's main in this process; return its exit status and what it printed."""
    capsys.readouterr()
    code = request_cli.main([*MOVE, '--request-id', request_id, '--timeout', str(timeout),
                             '--output', str(out)])
    return code, capsys.readouterr()


def _start_planner(ros_processes, ros_graph):
    planner = ros_processes.start(ros_processes.module('mtc_planner.ros.planner'),
                                  name='planner')
    ros_graph.wait_for_service(ComputePlan, 'compute_plan', timeout=STARTUP)
    ros_graph.wait_for_subscribers('plan_request', timeout=STARTUP)
    return planner


@pytest.mark.slow
def test_planner_killed_and_restarted(ros_processes, ros_graph, tmp_path, capsys):
    """While the planner is down, mtc-request reports no answer; the new planner answers."""
    first = _start_planner(ros_processes, ros_graph)
    code, printed = _mtc_request(capsys, tmp_path / 'before.json', 'before', 60)
    assert code == 0, printed.err
    first.kill()
    code, printed = _mtc_request(capsys, tmp_path / 'down.json', 'while-down', 2)
    assert code == request_cli.EXIT_TIMEOUT, printed.out + printed.err
    assert not (tmp_path / 'down.json').exists()
    second = _start_planner(ros_processes, ros_graph)
    code, printed = _mtc_request(capsys, tmp_path / 'after.json', 'after-restart', 60)
    assert code == 0, printed.err
    answer = json.loads((tmp_path / 'after.json').read_text())
    assert answer['request_id'] == 'after-restart' and answer['status'] == 0
    assert second.running() and 'while-down' not in second.output()


def test_unwritable_recording_leaves_the_other_nodes_running(
        ros_processes, ros_graph, tmp_path):
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder')
    recorder = ros_processes.start(ros_processes.module(
        'mtc_planner.ros.recorder', output_dir=str(blocker / 'bags'), status_period=0.05),
        name='recorder')
    sim = ros_processes.start(ros_processes.module('mtc_planner.ros.arm_sim', real_time=False),
                              name='arm_sim')
    planner = _start_planner(ros_processes, ros_graph)
    status = ros_graph.wait_for_message(RecorderStatus, 'recorder_status',
                                        lambda s: s.state == s.STATE_ERROR)
    assert str(blocker) in status.message
    ros_graph.wait_for_message(JointState, 'joint_states')
    answer = ros_graph.call(ComputePlan, 'compute_plan',
                            ComputePlan.Request(request=request('while-recorder-fails')))
    assert answer.result.status == 0, answer.result.message
    for proc in (recorder, planner, sim):
        assert proc.running(), proc.describe()
    assert 'cannot create a bag' in recorder.output()


def _stale_new_shm(before):
    """Fast DDS shm files created since `before` that no live process uses."""
    in_use = dds_env._files_in_use()
    return sorted(str(p) for p in dds_env.fastdds_shm_files() - before
                  if str(p) not in in_use and dds_env._segment_of(p) not in in_use)


@pytest.mark.slow
def test_nodes_stop_within_2s_and_leave_no_shm(ros_processes, ros_graph, tmp_path):
    """Recorder, simulator and planner stop on SIGINT or SIGTERM (one run, mixed signals)."""
    before = dds_env.fastdds_shm_files()
    procs = [ros_processes.start(ros_processes.module(
        'mtc_planner.ros.recorder', output_dir=str(tmp_path / 'runs')), name='recorder'),
        ros_processes.start(ros_processes.module('mtc_planner.ros.arm_sim'), name='arm_sim')]
    procs.append(_start_planner(ros_processes, ros_graph))
    ros_graph.wait_for_message(JointState, 'joint_states')
    ros_graph.wait_for_message(RecorderStatus, 'recorder_status',
                               lambda s: s.state == s.STATE_RECORDING)
    for proc, signum in zip(procs, (signal.SIGTERM, signal.SIGINT, signal.SIGTERM)):
        start = time.monotonic()
        assert proc.stop(signum, timeout=2.0) == 0, proc.describe()
        assert time.monotonic() - start < 2.0
    assert _stale_new_shm(before) == []


def _children(pid):
    """Return the pids of every live descendant of `pid` (from /proc)."""
    parents = {}
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / 'stat').read_text().rsplit(')', 1)[1].split()
            except OSError:
                continue
            if fields[0] != 'Z':
                parents.setdefault(int(fields[1]), []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        kids = parents.get(todo.pop(), [])
        out += kids
        todo += kids
    return out


def _alive(pid):
    try:
        os.kill(pid, 0)
        stat = Path(f'/proc/{pid}/stat').read_text()
    except (ProcessLookupError, FileNotFoundError):
        return False
    return stat.rsplit(')', 1)[1].split()[0] != 'Z'


@pytest.mark.slow
def test_demo_interrupted_mid_run_stops_every_child(tmp_path, ros_env):
    before = dds_env.fastdds_shm_files()
    proc = subprocess.Popen([sys.executable, '-m', 'mtc_planner.cli.demo', '--out',
                             str(tmp_path), '--scenario', 'plan_and_play'], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = set()
    try:
        # Interrupt once the nodes serve (the demo says so), in the middle of the scenario.
        deadline = time.monotonic() + STARTUP
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            seen.update(_children(proc.pid))
            if not line or 'mtc-demo: scenario' in line:
                break
        assert 'scenario plan_and_play' in line, line
        assert len(seen) >= 3, f'children seen: {seen}'
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in (0, 130), err
    assert [pid for pid in seen if _alive(pid)] == []
    assert _stale_new_shm(before) == []


def test_request_field_names_match_the_message():
    """The field names the reliability checks look for are PlanRequest's."""
    fields = set(PlanRequest.get_fields_and_field_types())
    assert {'start', 'goal', 'via_points', 'duration', 'sample_period', 'spring_stiffness',
            'spring_anchor', 'gravity', 'payload_mass', 'elbow', 'method', 'arm',
            'model'} <= fields
