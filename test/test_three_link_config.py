# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The n-link arm in the nodes' parameters, messages and files, checked without running ROS.

Joint names and link counts, the ``arm.*`` parameters of every node for any number of links
(an array of another length is named), ``config/three_link.yaml`` against
``config/arm_three_link.yaml`` and against each node's own validation, the arguments
``mtc-demo --arm`` gives the nodes, and a three-link PlanRequest.
"""

from pathlib import Path

from mtc_planner_msgs.msg import PlanRequest
import numpy as np
import pytest
import yaml

from mtc_planner.cli import demo_arm
from mtc_planner.cli.plan import load_arm_params
from mtc_planner.core.arm import Arm, ArmParams, joint_names, link_count
from mtc_planner.core.urdf import joint_names as urdf_joint_names
from mtc_planner.ros import arm_sim, convert, ilc, planner
from mtc_planner.ros.params import arm_params_from

ROOT = Path(__file__).resolve().parents[1]
THREE = ArmParams.uno1989_with_hand()
NODES = {'planner': planner, 'arm_sim': arm_sim, 'ilc': ilc}


def _defaults(module):
    return {spec.name: spec.default for spec in module.PARAMETERS}


def _arm_values(params, prefix='arm'):
    return {f'{prefix}.{k}': v for k, v in params.to_dict().items()}


def _flatten(tree, prefix=''):
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def test_joint_names_extend_the_two_link_names():
    assert joint_names(2) == convert.JOINT_NAMES == ('shoulder', 'elbow')
    assert joint_names(3) == ('shoulder', 'elbow', 'wrist')
    assert joint_names(5) == ('shoulder', 'elbow', 'wrist', 'joint4', 'joint5')
    assert convert.joint_names is joint_names
    assert urdf_joint_names(4) == list(joint_names(4))
    assert joint_names(0) == ()
    for bad in (-1, 2.0, True):
        with pytest.raises(ValueError, match='n must be a non-negative integer'):
            joint_names(bad)


@pytest.mark.parametrize('sizes, default, n', [
    ((2, 2, 2, 2, 2), 2, 2), ((3, 3, 3, 3, 3), 2, 3), ((2, 3, 3, 3, 3), 2, 3),
    ((3, 2, 2, 2, 2), 2, 2), ((1, 2, 2, 2, 2), 2, 2), ((1, 0, 0, 0, 0), 2, 2),
    ((1, 0, 0, 0, 0), 3, 3), ((2, 2, 3, 3, 4), 2, 2), ((2, 2, 3, 3, 4), 3, 3),
    ((4, 4, 3, 3, 1), 2, 3), ((4, 4, 4, 4, 4), 2, 4)])
def test_link_count_is_the_size_most_arrays_share(sizes, default, n):
    assert link_count(sizes, default) == n


def test_arm_parameters_take_any_number_of_links_and_name_the_odd_array():
    assert arm_params_from(_arm_values(THREE)) == THREE
    four = ArmParams(mass=(*THREE.mass, 0.3), length=(*THREE.length, 0.08),
                     com=(*THREE.com, 0.04), inertia=(*THREE.inertia, 0.002),
                     viscosity=(*THREE.viscosity, 0.05))
    assert arm_params_from(_arm_values(four)).n == 4
    vals = {**_arm_values(THREE), 'arm.mass': [0.9, 1.1]}
    with pytest.raises(ValueError, match=r'^arm\.mass must have 3 entries'):
        arm_params_from(vals)
    vals = {**_arm_values(ArmParams.uno1989()), 'arm.viscosity': [0.08, 0.08, 0.05]}
    with pytest.raises(ValueError, match=r'^arm\.viscosity must have 2 entries'):
        arm_params_from(vals)


@pytest.mark.parametrize('name, value, message', [
    ('initial_position', [0.3, 1.2], r'^initial_position must have 3 entries'),
    ('limits.position_lower', [-6.0, -3.0], r'^limits\.position_lower must have 3 entries'),
    ('limits.position_upper', [6.0, 3.0, 3.0, 3.0],
     r'^limits\.position_upper must have 3 entries'),
])
def test_simulator_per_joint_parameters_must_match_the_arm(name, value, message):
    data = yaml.safe_load((ROOT / 'config' / 'three_link.yaml').read_text())
    vals = {**_defaults(arm_sim), **_flatten(data['/**/arm_sim']['ros__parameters'])}
    cfg = arm_sim.config_from_values(vals)
    assert cfg.arm.n == 3 and cfg.x0.shape == (9,)
    with pytest.raises(ValueError, match=message):
        arm_sim.config_from_values({**vals, name: value})


def test_learning_controller_noise_levels_have_2n_entries():
    vals = {**_defaults(ilc), **_arm_values(THREE)}
    assert ilc.config_from_values({**vals, 'measurement_noise': [1e-4] * 6}).defaults.params.n \
        == 3
    with pytest.raises(ValueError, match='measurement_noise'):
        ilc.config_from_values({**vals, 'measurement_noise': [1e-4] * 4})


def test_three_link_node_file_gives_every_node_the_arm_file():
    arm = load_arm_params(str(ROOT / 'config' / 'arm_three_link.yaml'))
    assert arm == THREE
    data = yaml.safe_load((ROOT / 'config' / 'three_link.yaml').read_text())
    assert set(data) == {f'/**/{node}' for node in NODES}
    for node, module in NODES.items():
        given = _flatten(data[f'/**/{node}']['ros__parameters'])
        assert set(given) <= set(_defaults(module)), node
        cfg = module.config_from_values({**_defaults(module), **given})
        params = cfg.arm.params if node == 'arm_sim' else cfg.defaults.params
        assert params == arm, node
    for path in ('three_link.yaml', 'arm_three_link.yaml'):
        for line in (ROOT / 'config' / path).read_text().splitlines():
            if ':' in line and not line.strip().startswith(('#', '/**')) and \
                    not line.rstrip().endswith(':'):
                assert '#' in line, f'{path}: {line.strip()!r} has no comment'


@pytest.mark.parametrize('n', [2, 3, 4])
def test_demo_arguments_configure_every_node(n):
    params = THREE if n == 3 else ArmParams.uno1989() if n == 2 else ArmParams(
        mass=(*THREE.mass, 0.3), length=(*THREE.length, 0.08), com=(*THREE.com, 0.04),
        inertia=(*THREE.inertia, 0.002), viscosity=(*THREE.viscosity, 0.05))
    for node, args in demo_arm.node_arguments(params).items():
        assert args[::2] == ['-p'] * (len(args) // 2)
        given = {}
        for arg in args[1::2]:
            name, value = arg.split(':=', 1)
            given[name] = yaml.safe_load(value)
        module = NODES[node]
        cfg = module.config_from_values({**_defaults(module), **given})
        got = cfg.arm.params if node == 'arm_sim' else cfg.defaults.params
        assert got == params, node
    start, goal = demo_arm.postures(n)
    assert start.shape == goal.shape == (n,)
    # The hand goal is reachable: it is the hand of a posture.
    rmin, rmax = Arm(params).reach
    assert rmin <= np.hypot(*demo_arm.hand_goal(params)) <= rmax


def test_a_three_link_request_leaves_the_final_posture_free():
    msg = PlanRequest(request_id='three', duration=1.0)
    msg.start_state.position = [0.3, 1.2, 0.4]
    msg.goal.x, msg.goal.y = 0.2, 0.45
    spec = convert.plan_spec_from_request(msg, convert.PlannerDefaults(params=THREE))
    assert spec.problem.n == 3 and spec.problem.free_goal
    msg.goal_joints = [1.0, 0.9, -0.2]
    spec = convert.plan_spec_from_request(msg, convert.PlannerDefaults(params=THREE))
    assert not spec.problem.free_goal
    np.testing.assert_array_equal(spec.problem.qf, [1.0, 0.9, -0.2])
    msg.goal_joints = [1.0, 0.9]
    with pytest.raises(convert.RequestError, match='goal_joints must be 3'):
        convert.plan_spec_from_request(msg, convert.PlannerDefaults(params=THREE))


def test_trajectories_and_states_name_as_many_joints_as_their_arrays():
    t = np.array([0.0, 0.1])
    traj = convert.decode_joint_trajectory(convert.encode_joint_trajectory(
        t, z=np.zeros((2, 3))))
    assert tuple(traj.joint_names) == joint_names(3)
    assert list(convert.joint_trajectory_msg(t, q=np.zeros((2, 4))).joint_names) == \
        list(joint_names(4))
    assert list(convert.joint_state_msg([], [], [0.0] * 3).name) == list(joint_names(3))
    assert list(convert.joint_state_msg([0.0] * 2, [], []).name) == list(convert.JOINT_NAMES)


@pytest.mark.parametrize('content, needle', [
    (None, 'cannot read'), ('mass: [0.9, 1.1, 0.4]\n', 'missing arm params'),
    ('[1, 2]\n', 'must be a mapping'),
    ('mass: [0.9, 1.1, 0.4]\nlength: [0.25, 0.35]\ncom: [0.11, 0.15, 0.06]\n'
     'inertia: [0.065, 0.1, 0.003]\nviscosity: [0.08, 0.08, 0.05]\n', 'length'),
])
def test_demo_with_a_bad_arm_file_exits_2_naming_the_option(tmp_path, capsys, content, needle):
    from mtc_planner.cli import demo

    path = tmp_path / 'arm.yaml'
    if content is not None:
        path.write_text(content)
    assert demo.main(['--out', str(tmp_path / 'runs'), '--arm', str(path)]) == 2
    err = capsys.readouterr().err
    assert 'argument --arm' in err and needle in err, err
    assert not (tmp_path / 'runs').exists()


def test_demo_arm_options_that_do_not_go_together_exit_2(tmp_path, capsys):
    from mtc_planner.cli import demo

    arm = str(ROOT / 'config' / 'arm_three_link.yaml')
    for argv, option in ((['--arm', arm, '--movement', 'fig3b'], '--movement'),
                         (['--arm', arm, '--scenario', 'learn'], '--scenario'),
                         (['--scenario', 'arm_learn'], '--scenario')):
        assert demo.main(['--out', str(tmp_path), *argv]) == 2
        assert f'argument {option}' in capsys.readouterr().err
