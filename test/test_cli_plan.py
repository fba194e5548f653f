# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""Tests of ``mtc-plan``: options, JSON keys, exit codes, plots."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from mtc_planner.cli import plan as cli
from mtc_planner.core.arm import ArmParams
from mtc_planner.core.hamiltonian import HAVE_NUMBA
from mtc_planner.core.mtc import plan_min_torque_change

MOVE = ['--start', '0.075', '0.45', '--goal', '0.075', '0.30', '--duration', '0.6']
KEYS = {'model', 't', 'hand', 'joint_positions', 'joint_velocities', 'torques',
        'cost_torque_change', 'cost_jerk', 'via_times', 'solver'}


def _run(args, tmp_path, capsys):
    out = tmp_path / 'plan.json'
    rc = cli.main([*args, '--output', str(out)])
    err = capsys.readouterr().err
    doc = json.loads(out.read_text()) if out.exists() else None
    return rc, doc, err


@pytest.mark.parametrize('model', ['min-torque-change', 'min-jerk'])
def test_plan_writes_the_documented_json(model, tmp_path, capsys):
    rc, doc, err = _run(['--model', model, *MOVE, '--via', '0.03', '0.38'], tmp_path, capsys)
    assert rc == 0, err
    assert KEYS <= set(doc)
    assert doc['model'] == model
    n = len(doc['t'])
    assert n == 601 and doc['t'][0] == 0.0 and doc['t'][-1] == pytest.approx(0.6)
    assert np.shape(doc['hand']) == (n, 2)
    assert np.shape(doc['joint_positions']) == np.shape(doc['joint_velocities']) == (n, 2)
    assert np.shape(doc['torques']) == (n, 2)
    assert len(doc['via_times']) == 1 and 0.0 < doc['via_times'][0] < 0.6
    assert doc['cost_torque_change'] > 0 and doc['cost_jerk'] > 0
    solver = doc['solver']
    assert {'method', 'converged', 'iterations', 'solve_time_s'} <= set(solver)
    assert solver['converged'] is True and solver['solve_time_s'] > 0
    np.testing.assert_allclose(doc['hand'][0], [0.075, 0.45], atol=1e-9)
    np.testing.assert_allclose(doc['hand'][-1], [0.075, 0.30], atol=1e-9)


def test_json_matches_the_library(tmp_path, capsys):
    rc, doc, _ = _run([*MOVE, '--spring-k', '70', '--spring-anchor', '0.0', '0.25',
                       '--gravity', '0', '1.0', '--payload', '0.2', '--dt', '0.002'],
                      tmp_path, capsys)
    assert rc == 0
    from mtc_planner.core.arm import Arm
    from mtc_planner.core.forces import Spring
    from mtc_planner.core.problem import MovementProblem
    arm = Arm(gravity=(0.0, 1.0), payload_mass=0.2, hand_force=Spring(70.0, (0.0, 0.25)))
    ref = plan_min_torque_change(MovementProblem(arm=arm, duration=0.6, start=(0.075, 0.45),
                                                 goal=(0.075, 0.30), dt=0.002))
    np.testing.assert_allclose(doc['hand'], ref.hand, atol=1e-12)
    assert doc['cost_torque_change'] == pytest.approx(ref.cost_torque_change, rel=1e-12)
    assert len(doc['t']) == 301


@pytest.mark.skipif(not HAVE_NUMBA, reason='the paper scheme at 10 ms steps takes ~10 s '
                    'without numba; test_core_mtc_solvers covers it there')
def test_repeat_reports_the_median_and_method_selects_the_solver(tmp_path, capsys):
    # The paper's scheme steps at the sampling period: 10 ms keeps it quick without numba.
    rc, doc, _ = _run([*MOVE, '--repeat', '3', '--method', 'shooting', '--dt', '0.01'],
                      tmp_path, capsys)
    assert rc == 0
    assert doc['solver']['repeat'] == 3 and doc['solver']['method'] == 'shooting'
    assert len(doc['t']) == 61
    assert doc['solver']['iterations'] > 10


@pytest.mark.parametrize('args, option', [
    (['--start', '0.9', '0.45', '--goal', '0.075', '0.30', '--duration', '0.6'], '--start'),
    (['--start', '0.075', '0.45', '--goal', '0.0', '0.01', '--duration', '0.6'], '--goal'),
    (['--start', '0.075', '0.45', '--goal', '0.075', '0.30', '--duration', '0'], '--duration'),
    (['--start', '0.075', '0.45', '--goal', '0.075', '0.30', '--duration', '-1'], '--duration'),
    (['--start', 'nan', '0.45', '--goal', '0.075', '0.30', '--duration', '0.6'], '--start'),
    ([*MOVE, '--via', '0.9', '0.0'], '--via'),
    ([*MOVE, '--via', '0.075', '0.30'], '--via'),
    ([*MOVE, '--dt', '0'], '--dt'),
    ([*MOVE, '--dt', '1.0'], '--dt'),
    ([*MOVE, '--payload', '-1'], '--payload'),
    ([*MOVE, '--spring-k', '70'], '--spring-k'),
    ([*MOVE, '--spring-k', '-5', '--spring-anchor', '0', '0'], '--spring-k'),
    ([*MOVE, '--gravity', '0', 'inf'], '--gravity'),
    ([*MOVE, '--method', 'ipopt'], '--method'),
    ([*MOVE, '--model', 'min-jerk', '--method', 'msn'], '--method'),
    ([*MOVE, '--elbow', 'up'], '--elbow'),
    ([*MOVE, '--repeat', '0'], '--repeat'),
    ([*MOVE, '--arm', '/nonexistent/arm.yaml'], '--arm'),
    (['--start', '0.075', '0.45', '--duration', '0.6'], '--goal'),
    ([*MOVE, '--frobnicate'], '--frobnicate'),
])
def test_invalid_input_exits_2_with_one_line_naming_the_option(args, option, tmp_path, capsys):
    rc, doc, err = _run(args, tmp_path, capsys)
    assert rc == 2
    assert doc is None
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('mtc-plan: error:')
    assert option in lines[0]


def test_arm_yaml_is_read(tmp_path, capsys):
    params = ArmParams.uno1989().to_dict()
    params['mass'] = [1.2, 1.4]
    path = tmp_path / 'arm.yaml'
    path.write_text(yaml.safe_dump(params))
    rc, doc, _ = _run([*MOVE, '--arm', str(path)], tmp_path, capsys)
    assert rc == 0
    rc0, doc0, _ = _run(MOVE, tmp_path, capsys)
    assert doc['cost_torque_change'] > doc0['cost_torque_change']
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump({**params, 'colour': 'blue'}))
    rc, _, err = _run([*MOVE, '--arm', str(bad)], tmp_path, capsys)
    assert rc == 2 and '--arm' in err and 'colour' in err


def test_non_convergence_exits_3_and_still_writes_json(tmp_path, capsys, monkeypatch):
    real = cli.plan

    def one_iteration(problem, model, **options):
        return real(problem, model=model, maxiter=1, **options)

    monkeypatch.setattr(cli, 'plan', one_iteration)
    rc, doc, _ = _run(MOVE, tmp_path, capsys)
    assert rc == 3
    assert doc['solver']['converged'] is False and doc['solver']['iterations'] == 1
    assert KEYS <= set(doc)


def test_plot_draws_a_png(tmp_path, capsys):
    png = tmp_path / 'plan.png'
    rc, _, err = _run([*MOVE, '--via', '0.03', '0.38', '--plot', str(png)], tmp_path, capsys)
    assert rc == 0, err
    data = png.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10_000


def test_stdout_without_output_and_lazy_matplotlib():
    # A fresh interpreter: the JSON goes to stdout and planning never imports matplotlib.
    code = ('import sys, json; from mtc_planner.cli.plan import main; rc = main(%r); '
            "assert 'matplotlib' not in sys.modules; sys.exit(rc)" % (MOVE,))
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert KEYS <= set(doc)


# A moving state of the Table 1 arm: angles rad, velocities rad/s, torques N m.
STATE = ['0.3', '1.6', '1.5', '-0.9', '0.4', '-0.2']
MOVING = ['--start-state', *STATE, '--goal', '-0.05', '0.30', '--duration', '0.45']


@pytest.mark.parametrize('model', ['min-torque-change', 'min-jerk'])
def test_start_state_plans_from_the_moving_arm(model, tmp_path, capsys):
    rc, doc, err = _run(['--model', model, *MOVING], tmp_path, capsys)
    assert rc == 0, err
    state = np.array(STATE, dtype=float)
    np.testing.assert_allclose(doc['joint_positions'][0], state[:2], atol=1e-9)
    np.testing.assert_allclose(doc['joint_velocities'][0], state[2:4], atol=1e-9)
    np.testing.assert_allclose(doc['torques'][0], state[4:], atol=1e-8)
    np.testing.assert_allclose(doc['hand'][-1], [-0.05, 0.30], atol=1e-9)


@pytest.mark.parametrize('args, option', [
    (['--start', '0.075', '0.45', *MOVING], '--start-state'),
    (['--start-state', *STATE[:5], '--goal', '-0.05', '0.30', '--duration', '0.45'],
     '--start-state'),
    (['--start-state', *STATE[:5], 'nan', '--goal', '-0.05', '0.30', '--duration', '0.45'],
     '--start-state'),
    (['--goal', '-0.05', '0.30', '--duration', '0.45'], '--start'),
    ([*MOVING, '--model', 'min-jerk', '--elbow', 'negative'], '--elbow'),
])
def test_bad_start_state_exits_2_naming_the_option(args, option, tmp_path, capsys):
    rc, doc, err = _run(args, tmp_path, capsys)
    assert rc == 2 and doc is None
    lines = err.strip().splitlines()
    assert len(lines) == 1 and option in lines[0], err


def _three_link_yaml(tmp_path):
    path = tmp_path / 'three.yaml'
    path.write_text(yaml.safe_dump(ArmParams.uno1989_with_hand().to_dict()))
    return str(path)


def test_ends_in_joints_give_the_hand_plan(tmp_path, capsys):
    rc, by_hand, _ = _run(MOVE, tmp_path, capsys)
    q = by_hand['joint_positions']
    joints = ['--start-joints', *map(repr, q[0]), '--goal-joints', *map(repr, q[-1]),
              '--duration', '0.6']
    rc2, by_joints, _ = _run(joints, tmp_path, capsys)
    assert rc == rc2 == 0
    np.testing.assert_allclose(by_joints['joint_positions'], q, atol=1e-12)


def test_three_link_arm_with_a_hand_goal_chooses_the_posture(tmp_path, capsys):
    rc, doc, err = _run(['--arm', _three_link_yaml(tmp_path), '--start-joints', '0.3', '1.2',
                         '0.4', '--goal', '0.2', '0.45', '--duration', '1'], tmp_path, capsys)
    assert rc == 0, err
    assert len(doc['joint_positions'][-1]) == 3
    np.testing.assert_allclose(doc['hand'][-1], [0.2, 0.45], atol=1e-9)


@pytest.mark.parametrize('args, options', [
    (['--start', '0.075', '0.45', '--start-joints', '0.3', '1.2', '--goal', '0.075', '0.3'],
     ('--start', '--start-joints')),
    (['--start', '0.075', '0.45', '--goal', '0.075', '0.3', '--goal-joints', '0.3', '1.2'],
     ('--goal', '--goal-joints')),
    (['--start-joints', '0.3', '1.2', '0.4', '--goal', '0.075', '0.3'], ('--start-joints',)),
    (['--start-joints', '0.3', '1.2', '--goal-joints', '1.0'], ('--goal-joints',)),
])
def test_ends_given_twice_or_of_the_wrong_length_exit_2(args, options, tmp_path, capsys):
    rc, doc, err = _run([*args, '--duration', '0.6'], tmp_path, capsys)
    assert rc == 2 and doc is None
    assert all(option in err for option in options), err


@pytest.mark.parametrize('args, option', [
    (['--start-joints', '0.3', '1.2', '--goal', '0.0', '0.5'], '--start-joints'),
    (['--start', '0.1', '0.4', '--goal', '0.0', '0.5'], '--start'),
    (['--start-joints', '0.3', '1.2', '0.4', '--goal', '0.0', '0.9'], '--goal'),
])
def test_three_link_bad_ends_exit_2_naming_the_option(args, option, tmp_path, capsys):
    rc, _, err = _run(['--arm', _three_link_yaml(tmp_path), *args, '--duration', '1'],
                      tmp_path, capsys)
    assert rc == 2
    assert f'argument {option}:' in err


def test_urdf_is_the_simulators_robot_description(tmp_path, capsys):
    from mtc_planner.ros import arm_sim

    params = ArmParams.uno1989().to_dict()
    params['length'] = [0.3, 0.4]
    arm_file = tmp_path / 'arm.yaml'
    arm_file.write_text(yaml.safe_dump(params))
    urdf = tmp_path / 'arm.urdf'
    assert cli.main(['--urdf', str(urdf), '--arm', str(arm_file), '--payload', '0.5']) == 0
    values = {spec.name: spec.default for spec in arm_sim.PARAMETERS}
    values.update({f'arm.{k}': v for k, v in params.items()}, payload_mass=0.5)
    assert urdf.read_text() == arm_sim.robot_description(arm_sim.config_from_values(values))
    assert '<cylinder radius="0.02" length="0.4" />' in urdf.read_text()
    # No movement: nothing planned, nothing on stdout.
    assert capsys.readouterr().out == ''


def test_urdf_of_three_links_and_errors_name_the_option(tmp_path, capsys):
    params = {'mass': [0.9, 1.1, 0.4], 'length': [0.25, 0.35, 0.12], 'com': [0.11, 0.15, 0.05],
              'inertia': [0.065, 0.1, 0.0015], 'viscosity': [0.08, 0.08, 0.05]}
    arm_file = tmp_path / 'arm3.yaml'
    arm_file.write_text(yaml.safe_dump(params))
    urdf = tmp_path / 'arm3.urdf'
    assert cli.main(['--urdf', str(urdf), '--arm', str(arm_file)]) == 0
    assert 'name="wrist" type="continuous"' in urdf.read_text()
    assert cli.main(['--urdf', str(tmp_path / 'no' / 'such' / 'dir.urdf')]) == 2
    assert '--urdf' in capsys.readouterr().err
