# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
``mtc-bag``: inspect, export and plot recordings without ROS.

Sub-commands::

    mtc-bag info BAG                          topics, types, counts, duration, time range
    mtc-bag export BAG --topic T --csv FILE   one row per message, one column per field
    mtc-bag plot BAG --out FILE.png           planned vs executed hand paths and speed,
                                              learning-controller error per iteration

``BAG`` is a rosbag2 folder or an ``.mcap`` file. ``plot`` uses, when present: every topic of
type mtc_planner_msgs/msg/PlanResult (``plan_result``: the planned ``hand_path`` over
``time``; recordings of the older layout with a ``trajectory`` field too), the topic
``hand_position``
(geometry_msgs/PointStamped, the executed hand path, split into movements at pauses in the
stream) and every topic of type mtc_planner_msgs/msg/IlcIteration (terminal error per
iteration); panels whose topics are missing say so.
"""

import argparse
import csv
from datetime import datetime
import json
import sys

import numpy as np

from mtc_planner.bag.reader import bag_info, format_size, read_bag, read_topic, time_seconds

__all__ = ['main']

PLAN_RESULT_TYPE = 'mtc_planner_msgs/msg/PlanResult'
ILC_ITERATION_TYPE = 'mtc_planner_msgs/msg/IlcIteration'
HAND_POSITION_TOPIC = 'hand_position'
# A pause in the hand_position stream longer than this many median sample periods separates
# two movements.
_MOVEMENT_GAP_FACTOR = 20.0
# Movements and plans drawn at most (the last ones), to keep the figure legible.
_MAX_CURVES = 6


def _format_time(stamp_ns):
    seconds, nanoseconds = divmod(int(stamp_ns), 1_000_000_000)
    local = datetime.fromtimestamp(seconds)
    return f'{local:%b %d %Y %H:%M:%S}.{nanoseconds:09d} ({seconds}.{nanoseconds:09d})'


def info_text(path):
    """
    Return the ``mtc-bag info`` report of a bag, laid out as ``ros2 bag info`` prints it.

    Parameters
    ----------
    path : str
        Bag folder or ``.mcap`` file.

    Returns
    -------
    str

    """
    info = bag_info(path)
    label = '{:<19}'.format
    lines = [
        label('Files:') + ('\n' + label('')).join(str(f.name) for f in info.files),
        label('Bag size:') + format_size(info.size),
        label('Storage id:') + 'mcap',
        label('ROS Distro:') + (info.ros_distro or 'unknown'),
        label('Duration:') + f'{info.duration / 1e9:.9f}s',
        label('Start:') + _format_time(info.start_time),
        label('End:') + _format_time(info.end_time),
        label('Messages:') + str(info.message_count),
    ]
    topics = [f'Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | '
              f'Serialization Format: {t.serialization_format}' for t in info.topics]
    lines.append(label('Topic information:') + ('\n' + label('')).join(topics))
    if not info.complete:
        lines.append(label('Complete:') + 'no: no summary (the recorder did not finish the '
                     'file); counts are those of the complete chunks')
    return '\n'.join(lines) + '\n'


def _csv_columns(name, column):
    """Yield (header, per-row cell function) for one flattened field."""
    if column.dtype != object and column.ndim > 1:
        width = int(np.prod(column.shape[1:]))
        flat = column.reshape(column.shape[0], width)
        for index in range(width):
            position = np.unravel_index(index, column.shape[1:])
            suffix = ''.join(f'[{i}]' for i in position)
            yield name + suffix, (lambda row, k=index: flat[row, k])
    elif column.dtype == object:
        yield name, (lambda row: json.dumps(np.asarray(column[row]).tolist()))
    else:
        yield name, (lambda row: column[row])


def export_csv(path, topic, stream):
    """
    Write one topic of a bag as CSV: ``log_time``, ``publish_time`` (ns), then each field.

    Parameters
    ----------
    path : str
        Bag folder or ``.mcap`` file.
    topic : str
        Topic name.
    stream : file-like
        Text stream written to.

    Returns
    -------
    int
        Rows written (messages).

    Raises
    ------
    KeyError
        If the bag has no such topic.

    Notes
    -----
    Fixed-shape fields are spread over one column per element (``name[i]``); fields whose
    shape varies between messages are written as a JSON list in one column.

    """
    arrays = read_topic(path, topic)
    headers = ['log_time', 'publish_time']
    cells = [lambda row: arrays.log_time[row], lambda row: arrays.publish_time[row]]
    for name, column in arrays.fields.items():
        for header, cell in _csv_columns(name, column):
            headers.append(header)
            cells.append(cell)
    writer = csv.writer(stream)
    writer.writerow(headers)
    for row in range(len(arrays)):
        writer.writerow([_csv_value(cell(row)) for cell in cells])
    return len(arrays)


def _csv_value(value):
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return repr(value)
    return value


def _speed(t, x, y):
    """Return the hand speed, m/s, shape (M,), from positions (m) sampled at times t (s)."""
    if len(t) < 2:
        return np.zeros(len(t))
    return np.hypot(np.gradient(x, t), np.gradient(y, t))


def _plan_samples(message):
    """
    Return a decoded PlanResult's sample times (N,) s and hand path (N, 2) m.

    Recordings made before PlanResult carried flat arrays hold ``trajectory`` (a
    JointTrajectory) and ``hand_path`` as ``geometry_msgs/Point[]``: both are read.
    """
    if hasattr(message, 'time'):
        t = np.asarray(message.time, dtype=float)
        return t, np.asarray(message.hand_path, dtype=float).reshape(-1, 2)
    t = np.array([time_seconds(p.time_from_start.sec, p.time_from_start.nanosec)
                  for p in message.trajectory.points], dtype=float)
    return t, np.array([(p.x, p.y) for p in message.hand_path], dtype=float).reshape(-1, 2)


def _planned_paths(bag):
    """Return [(label, t, x, y)] of the successful plans in the bag (last ones)."""
    paths = []
    for topic, arrays in sorted(bag.items()):
        if arrays.type != PLAN_RESULT_TYPE:
            continue
        for index, message in enumerate(arrays.messages):
            if message.status != 0:
                continue
            t, hand = _plan_samples(message)
            if len(t) < 2 or hand.shape != (len(t), 2):
                continue
            x, y = hand[:, 0], hand[:, 1]
            name = message.request_id or f'{topic}[{index}]'
            paths.append((f'planned {name}', t, x, y))
    return paths[-_MAX_CURVES:]


def _executed_paths(bag):
    """Return [(label, t, x, y)] of the movements on a hand_position topic (last ones)."""
    topics = [name for name in sorted(bag) if name.rsplit('/', 1)[-1] == HAND_POSITION_TOPIC]
    if not topics:
        return []
    arrays = bag[topics[0]]
    t = time_seconds(arrays['header.stamp.sec'], arrays['header.stamp.nanosec'])
    if not np.any(t):
        t = arrays.log_time * 1e-9
    x, y = np.asarray(arrays['point.x'], float), np.asarray(arrays['point.y'], float)
    order = np.argsort(t, kind='stable')
    t, x, y = t[order], x[order], y[order]
    if len(t) < 2:
        return [('executed', t - t[:1], x, y)] if len(t) else []
    steps = np.diff(t)
    gap = _MOVEMENT_GAP_FACTOR * max(float(np.median(steps)), 1e-9)
    bounds = [0, *(np.flatnonzero(steps > gap) + 1).tolist(), len(t)]
    movements = [(f'executed #{k + 1}', t[a:b] - t[a], x[a:b], y[a:b])
                 for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:])) if b - a >= 2]
    return movements[-_MAX_CURVES:]


def _ilc_errors(bag):
    """Return [(label, iteration, terminal_position_error)] per learned goal."""
    curves = []
    for topic, arrays in sorted(bag.items()):
        if arrays.type != ILC_ITERATION_TYPE:
            continue
        goals = np.asarray(arrays['goal_id'])
        for goal in dict.fromkeys(goals.tolist()):
            keep = goals == goal
            curves.append((f'{goal or topic}', np.asarray(arrays['iteration'])[keep],
                           np.asarray(arrays['terminal_position_error'], float)[keep]))
    return curves[-_MAX_CURVES:]


def plot(path, out):
    """
    Draw planned vs executed hand paths and speed, and the ILC error per iteration, as PNG.

    Parameters
    ----------
    path : str
        Bag folder or ``.mcap`` file.
    out : str
        PNG file written.

    Returns
    -------
    dict
        Counts of what was drawn: ``planned``, ``executed`` and ``ilc`` curves.

    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    bag = read_bag(path)
    planned, executed, ilc = _planned_paths(bag), _executed_paths(bag), _ilc_errors(bag)
    figure, (ax_path, ax_speed, ax_ilc) = plt.subplots(1, 3, figsize=(15, 4.8))
    for label, t, x, y in planned:
        ax_path.plot(x, y, '--', label=label)
        ax_speed.plot(t, _speed(t, x, y), '--', label=label)
    for label, t, x, y in executed:
        ax_path.plot(x, y, '-', label=label)
        ax_speed.plot(t, _speed(t, x, y), '-', label=label)
    for label, iterations, errors in ilc:
        ax_ilc.semilogy(iterations, np.maximum(errors, 1e-12), 'o-', label=label)
    ax_path.set(title='Hand path', xlabel='x (m)', ylabel='y (m)')
    ax_path.set_aspect('equal', adjustable='datalim')
    ax_speed.set(title='Hand speed', xlabel='time from movement start (s)',
                 ylabel='speed (m/s)')
    ax_ilc.set(title='Learning controller', xlabel='iteration',
               ylabel='terminal position error (m)')
    for axis, present, missing in (
            (ax_path, planned or executed, 'no plan_result or hand_position in this bag'),
            (ax_speed, planned or executed, 'no plan_result or hand_position in this bag'),
            (ax_ilc, ilc, 'no ilc_iteration in this bag')):
        if present:
            axis.legend(fontsize='small')
        else:
            axis.text(0.5, 0.5, missing, ha='center', va='center', transform=axis.transAxes)
    figure.suptitle(str(path))
    figure.tight_layout()
    figure.savefig(out, dpi=100)
    plt.close(figure)
    return {'planned': len(planned), 'executed': len(executed), 'ilc': len(ilc)}


def _parser():
    parser = argparse.ArgumentParser(prog='mtc-bag', description='Inspect, export and plot '
                                     'recordings (rosbag2 MCAP folders or files) without ROS.')
    commands = parser.add_subparsers(dest='command', required=True)
    info = commands.add_parser('info', help='topics, types, counts, duration, time range')
    info.add_argument('bag')
    export = commands.add_parser('export', help='write one topic as a CSV table')
    export.add_argument('bag')
    export.add_argument('--topic', required=True)
    export.add_argument('--csv', required=True, metavar='FILE', help="output file, '-': stdout")
    plotting = commands.add_parser('plot', help='planned vs executed hand paths, speed, '
                                   'ILC error per iteration')
    plotting.add_argument('bag')
    plotting.add_argument('--out', required=True, metavar='FILE.png')
    return parser


def main(argv=None):
    """
    Run ``mtc-bag``; see the module docstring and ``mtc-bag --help``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments after the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 on success, 1 when the bag or topic cannot be read or the output written.

    """
    args = _parser().parse_args(argv)
    try:
        if args.command == 'info':
            sys.stdout.write(info_text(args.bag))
        elif args.command == 'export':
            if args.csv == '-':
                export_csv(args.bag, args.topic, sys.stdout)
            else:
                with open(args.csv, 'w', newline='', encoding='utf-8') as stream:
                    rows = export_csv(args.bag, args.topic, stream)
                print(f'wrote {rows} rows of {args.topic} to {args.csv}')
        else:
            drawn = plot(args.bag, args.out)
            print(f'wrote {args.out}: {drawn["planned"]} planned, {drawn["executed"]} '
                  f'executed, {drawn["ilc"]} learning curves')
    except (OSError, KeyError, ValueError) as error:
        print(f'mtc-bag: {error}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
