# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""``mtc-demo`` as a user runs it: it finishes, and it leaves no process and no shm file behind."""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys

import pytest

from mtc_planner.ros import dds_env

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie is gone for our purpose, but the demo reaps its children anyway.
    with open(f'/proc/{pid}/stat', encoding='ascii') as stat:
        return stat.read().split()[2] != 'Z'


def _stale_new_shm(before):
    """Fast DDS shm files created since `before` that no live process uses."""
    # dds_env's own notion of "in use" (open or mapped by a live process); files of the
    # other ROS processes on this machine are in use and do not count.
    in_use = dds_env._files_in_use()
    return sorted(str(p) for p in dds_env.fastdds_shm_files() - before
                  if str(p) not in in_use and dds_env._segment_of(p) not in in_use)


def _run_folder(out):
    (folder,) = list(out.iterdir())
    return folder, json.loads((folder / 'summary.json').read_text())


def test_demo_runs_and_cleans_up(tmp_path, ros_env):
    before = dds_env.fastdds_shm_files()
    # The learning scenarios belong to the learning controller's tests; `make demo` runs them.
    proc = subprocess.run([sys.executable, '-m', 'mtc_planner.cli.demo', '--out',
                           str(tmp_path), '--scenario', 'plan_and_play'], env=ros_env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for line in ('movement     fig3f', 'C_T', 'final error', 'plot', 'recording',
                 'foxglove     open', 'mtc_planner.json'):
        assert line in proc.stdout
    folder, summary = _run_folder(tmp_path)
    (scenario,) = summary['scenarios']
    assert scenario['scenario'] == 'plan_and_play'
    assert scenario['final_hand_error'] < 1e-3 and scenario['max_path_deviation'] < 1e-3
    assert (folder / 'paths.png').stat().st_size > 0
    assert summary['recording'] and (folder / 'bag' / 'metadata.yaml').exists()
    assert {s['by'] for s in summary['stopped'].values()} == {'SIGINT'}
    assert all(s['returncode'] == 0 for s in summary['stopped'].values())
    assert not [n for n, s in summary['stopped'].items() if _alive(s['pid'])]
    assert _stale_new_shm(before) == []


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


# 'ignored': started as a shell without job control starts a background job, with SIGINT
# ignored (one fresh-clone run so: the demo went on through its scenarios); kill -INT must
# still stop it.
@pytest.mark.parametrize('sigint', ['default', 'ignored'])
def test_ctrl_c_stops_every_child(tmp_path, ros_env, sigint):
    before = dds_env.fastdds_shm_files()
    proc = subprocess.Popen([sys.executable, '-m', 'mtc_planner.cli.demo', '--out',
                             str(tmp_path)], env=ros_env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=_ignore_sigint if sigint == 'ignored' else None)
    try:
        # Interrupt while the children are starting up: the hardest moment to clean up.
        assert 'starting the nodes' in proc.stdout.readline()
        assert 'waiting for them on the ROS graph' in proc.stdout.readline()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert 'interrupted' in err
    _, summary = _run_folder(tmp_path)
    assert set(summary['stopped']) >= {'planner', 'arm_sim'}
    assert not [n for n, s in summary['stopped'].items() if _alive(s['pid'])]
    assert _stale_new_shm(before) == []


@pytest.mark.parametrize('option, value', [('--sensor-noise', '-1e-4'),
                                           ('--motor-noise', 'nan')])
def test_bad_noise_options_name_the_option(option, value, capsys):
    from mtc_planner.cli import demo

    assert demo.main([f'{option}={value}']) == 2
    assert option in capsys.readouterr().err


def test_demo_double_step_takes_the_moving_arm_over(tmp_path, ros_env):
    proc = subprocess.run([sys.executable, '-m', 'mtc_planner.cli.demo', '--out',
                           str(tmp_path), '--scenario', 'double_step'], env=ros_env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.count('double step  ') == 2
    folder, summary = _run_folder(tmp_path)
    (scenario,) = summary['scenarios']
    assert set(scenario['models']) == {'min-torque-change', 'min-jerk'}
    for model, got in scenario['models'].items():
        assert got['final_hand_error'] < 1e-4, model
        assert got['max_joint_acceleration'] < 200.0 and got['max_torque_step'] < 0.1, model
        assert 'hand-over' in got['first_rollout'], model
    assert (folder / 'double_step.png').stat().st_size > 0
    assert summary['recording'] and (folder / 'bag' / 'metadata.yaml').exists()
    assert '/goal' in (folder / 'bag' / 'metadata.yaml').read_text()


def test_demo_on_a_three_link_arm(tmp_path, ros_env):
    """``mtc-demo --arm``: a hand goal with the posture free, played, learned, recorded."""
    from mtc_planner.bag import reader

    arm = str(Path(__file__).resolve().parents[1] / 'config' / 'arm_three_link.yaml')
    proc = subprocess.run([sys.executable, '-m', 'mtc_planner.cli.demo', '--out',
                           str(tmp_path), '--arm', arm], env=ros_env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert '3 links (shoulder, elbow, wrist)' in proc.stdout
    folder, summary = _run_folder(tmp_path)
    played, learned = summary['scenarios']
    assert played['scenario'] == 'arm_plan_and_play' and learned['scenario'] == 'arm_learn'
    assert played['joint_names'] == ['shoulder', 'elbow', 'wrist']
    assert len(played['final_posture']) == 3
    assert played['planned_final_hand_error'] < 1e-9
    assert played['final_hand_error'] < 1e-3 and played['max_path_deviation'] < 1e-3
    assert learned['converged'] and learned['terminal_error'] < 1e-4
    # Forward differences: the nominal rollout and 3n = 9 perturbed ones per iteration.
    assert learned['rollouts'] == 10 * learned['iterations'] + 1
    assert learned['open_loop_final_error'] > 10 * learned['terminal_error']
    states = reader.read_topic(folder / 'bag', '/joint_states')
    assert {tuple(m.name) for m in states.messages} == {('shoulder', 'elbow', 'wrist')}
    assert all(s['returncode'] == 0 for s in summary['stopped'].values())
