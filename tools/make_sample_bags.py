# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Make the sample recordings of ``bags/`` with the project's own nodes.

``python tools/make_sample_bags.py --out bags/`` starts, for each recording, the nodes as
separate processes (recorder, planner, learning controller, arm simulator as fast as
possible) on a random domain with local-only discovery, through :class:`mtc_planner.cli.demo.
Demo`, drives one scenario, stops the recording and the nodes:

- ``free_learned``: the free movement T3 -> T6 (``fig3b``): its minimum torque-change plan,
  then the movement learned on the simulator by the learning controller;
- ``via_point_plan``: T3 -> P1 -> T5 (``fig5b``) planned by both models;
- ``spring_plan``: T4 -> T6 against the 70 N/m spring (``fig6c``) planned by both models.

Every recording holds the viewer topics too (``robot_description``, the markers and hand
speeds of :mod:`mtc_planner.ros.markers`), for ``docs/foxglove/mtc_planner.json``.

Chunks are zstd-compressed. A recording over :data:`MAX_BYTES` is made again without its
1 kHz streams (``joint_states``, ``hand_position``; ``executed_trajectory`` holds each rollout
whole). Existing recordings of the same name are replaced. Exit status: 0 on success, 1 when
a recording failed.
"""

import argparse
from pathlib import Path
import shutil
import sys
import tempfile

from mtc_planner.cli.demo import _request, Demo, DemoError
from mtc_planner.core.targets import MOVEMENTS

#: Largest size of a sample recording, bytes.
MAX_BYTES = 2 * 1024 * 1024
#: Topics of the learned movement; the last two are the 1 kHz streams dropped if too large.
LEARN_TOPICS = ('ilc_goal', 'ilc_iteration', 'learned_trajectory', 'plan_result',
                'planned_trajectory', 'rollout_status', 'executed_trajectory',
                'robot_description', 'arm_markers', 'plan_markers', 'ilc_markers',
                'planned_hand_speed', 'executed_hand_speed', 'joint_states', 'hand_position')
FAST_TOPICS = ('joint_states', 'hand_position')
#: Topics of the plans.
PLAN_TOPICS = ('plan_request', 'plan_result', 'planned_trajectory', 'robot_description',
               'plan_markers', 'planned_hand_speed')
#: Planning models of the plan recordings, in order.
MODELS = ('min-torque-change', 'min-jerk')
#: Bound of the nodes' start-up, s (a cold cache compiles the solver kernels).
STARTUP_TIMEOUT = 300.0


class _RecordingDemo(Demo):
    """A :class:`Demo` whose recorder records `topics` zstd-compressed into `bag_name`."""

    def __init__(self, out_dir, movement, bag_name, topics):
        super().__init__(out_dir, 120.0, movement)
        self.bag_name = bag_name
        self.topics = tuple(topics)

    def start(self, name, module, *ros_args):
        """Start a node; the recorder with this recording's name, topics and compression."""
        if name == 'recorder':
            # Later -p assignments override the demo's own output_dir/bag_name.
            ros_args = (*ros_args, '-p', f'output_dir:={self.out_dir}',
                        '-p', f'bag_name:={self.bag_name}',
                        '-p', f'topics:=[{", ".join(self.topics)}]',
                        '-p', 'compression:=zstd')
        return super().start(name, module, *ros_args)


def _ready(demo, publishers):
    """Start the system, create this process's `publishers` ({topic: type}), wait for all."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    demo.start_system()
    reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    made = {t: demo.node.create_publisher(k, t, reliable) for t, k in publishers.items()}
    demo.wait_ready(demo.topics, STARTUP_TIMEOUT)
    return made


def _plan_models(demo, publisher, models, recorded):
    """Publish a plan request of the movement per model; wait for each successful result."""
    from mtc_planner_msgs.msg import PlanResult
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from mtc_planner.ros import convert

    answers = {}
    demo.node.create_subscription(
        PlanResult, 'plan_result', lambda msg: answers.setdefault(msg.request_id, msg),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    # The planner, and the recorder when the requests are recorded.
    demo.spin_until(lambda: publisher.get_subscription_count() >= 1 + recorded,
                    'the subscribers of plan_request')
    lines = []
    for model in models:
        request_id = f'sample-{demo.movement.name}-{model}'
        publisher.publish(_request(demo.movement, request_id, model))
        outcome = convert.outcome_from_msg(
            demo.spin_until(lambda r=request_id: answers.get(r), f'the {model} plan'))
        if not outcome.ok:
            raise DemoError(f'{model} plan failed: {outcome.message}')
        lines.append(f'{model}: planned in {1e3 * outcome.solve_time:.0f} ms')
    return lines


def _learn(demo):
    from mtc_planner_msgs.msg import PlanRequest

    # A publisher on ilc_goal before the wait, so that the recorder is subscribed to it
    # (and the learner's goal publisher matched at creation) when the goal goes out.
    made = _ready(demo, {'ilc_goal': PlanRequest, 'plan_request': PlanRequest})
    # The learner asks the planner through a service: the plan it starts from is published
    # on plan_result/planned_trajectory by a request of its own.
    lines = _plan_models(demo, made['plan_request'], MODELS[:1], recorded=False)
    run = demo.learn(f'sample-{demo.movement.name}-learn')
    return lines + [f'learned in {run["iterations"]} iterations ({run["rollouts"]} rollouts), '
                    f'{1e3 * run["terminal_error"]:.2e} mm from the goal']


def _plan(demo):
    from mtc_planner_msgs.msg import PlanRequest

    publisher = _ready(demo, {'plan_request': PlanRequest})['plan_request']
    return _plan_models(demo, publisher, MODELS, recorded=True)


def _bag_size(folder):
    return sum(p.stat().st_size for p in Path(folder).iterdir())


def record(out, name, movement, topics, scenario):
    """
    Make one recording ``out/name`` of `scenario` with the nodes recording `topics`.

    Parameters
    ----------
    out : pathlib.Path
        Folder of the recordings.
    name : str
        Recording (folder) name.
    movement : mtc_planner.core.targets.Movement
        Movement of the scenario.
    topics : sequence of str
        Topics recorded.
    scenario : callable
        ``scenario(demo)`` runs the scenario and returns summary lines.

    Returns
    -------
    list of str
        The summary lines.

    Raises
    ------
    DemoError
        A stage failed or a node did not stop cleanly.

    """
    with tempfile.TemporaryDirectory(prefix=f'sample-{name}-') as work:
        demo = _RecordingDemo(Path(work), movement, name, topics)
        try:
            lines = scenario(demo)
        finally:
            stopped = demo.stop()
        unclean = {n: s for n, s in stopped.items() if s[0] != 0 or s[1] == 'SIGKILL'}
        if unclean:
            raise DemoError(f'{name}: nodes did not stop cleanly: {unclean}')
        target = out / name
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(Path(work) / name, target)
    return lines


def main(argv=None):
    """Make the recordings; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', default='bags', type=Path, help='folder (default: bags)')
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = [('free_learned', MOVEMENTS['fig3b'], LEARN_TOPICS, _learn),
            ('via_point_plan', MOVEMENTS['fig5b'], PLAN_TOPICS, _plan),
            ('spring_plan', MOVEMENTS['fig6c'], PLAN_TOPICS, _plan)]
    try:
        for name, movement, topics, scenario in jobs:
            lines = record(args.out, name, movement, topics, scenario)
            if _bag_size(args.out / name) > MAX_BYTES and set(FAST_TOPICS) & set(topics):
                print(f'{name}: over {MAX_BYTES} bytes; again without {FAST_TOPICS}')
                topics = [t for t in topics if t not in FAST_TOPICS]
                lines = record(args.out, name, movement, topics, scenario)
            print(f'{name}: {_bag_size(args.out / name)} bytes; ' + '; '.join(lines),
                  flush=True)
    except DemoError as error:
        sys.stderr.write(f'make_sample_bags: error: {error}\n')
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
