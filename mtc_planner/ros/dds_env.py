# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
DDS environment for the processes this package starts: local discovery and shm housekeeping.

Two facts of Fast DDS shape this module:

- Discovery multicast leaves the machine unless ``ROS_AUTOMATIC_DISCOVERY_RANGE`` says
  ``LOCALHOST`` (``ROS_LOCALHOST_ONLY`` is deprecated in Jazzy), so every process we launch gets
  that setting and a ``ROS_DOMAIN_ID``.
- A participant killed with SIGKILL leaves its shared-memory segments in ``/dev/shm``. Live
  participants keep their segments open or mapped, so a segment no process has open is garbage.

Nothing here imports rclpy: launchers and tests use it before any ROS context exists.
"""

import os
from pathlib import Path
import random

__all__ = ['local_ros_env', 'use_project_profile', 'FASTDDS_PROFILE', 'PROFILE_VARIABLE',
           'fastdds_shm_files', 'clean_stale_shm']

#: The package's Fast DDS defaults (the participant announcement period; see the file).
FASTDDS_PROFILE = Path(__file__).with_name('fastdds_profile.xml')
#: The variable Fast DDS 2.x (ROS 2 Jazzy) reads its default profiles file from.
PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'

#: Domain IDs handed out at random. 1..100 stays clear of 0 (everyone's default) and of the
#: range where Fast DDS port numbers would overflow with many participants.
DOMAIN_ID_RANGE = (1, 100)

_SHM_DIR = Path('/dev/shm')
_SHM_PREFIXES = ('fastrtps_', 'fast_datasharing', 'sem.fastrtps_')


def local_ros_env(base=None, domain_id=None, rng=None):
    """
    Return an environment for a ROS process whose discovery stays on this machine.

    Parameters
    ----------
    base : mapping, optional
        Environment to start from; ``os.environ`` by default.
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` to use. By default the one in `base` is kept when set, otherwise one
        is drawn from `DOMAIN_ID_RANGE`.
    rng : random.Random, optional
        Generator for the draw; a fresh unseeded one by default (the draw only needs to avoid
        other runs on this machine, not to be reproducible).

    Returns
    -------
    dict
        The environment, with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a domain ID,
        with the deprecated ``ROS_LOCALHOST_ONLY`` removed so it cannot conflict, and with
        the package's Fast DDS profile unless `base` names one (:func:`use_project_profile`).

    """
    env = dict(os.environ if base is None else base)
    use_project_profile(env)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)
    if domain_id is None:
        domain_id = env.get('ROS_DOMAIN_ID') or (rng or random.Random()).randint(
            *DOMAIN_ID_RANGE)
    domain_id = int(domain_id)
    if not DOMAIN_ID_RANGE[0] <= domain_id <= 232:
        raise ValueError(f'domain_id must be in 1..232, got {domain_id}')
    env['ROS_DOMAIN_ID'] = str(domain_id)
    return env


def use_project_profile(environ=None):
    """
    Point Fast DDS at :data:`FASTDDS_PROFILE` in ``environ`` unless a profile is already set.

    Call it before the process's first ROS context: Fast DDS reads the variable when it
    creates its first participant.

    Parameters
    ----------
    environ : mutable mapping, optional
        ``os.environ`` by default (the process itself).

    Returns
    -------
    str
        The profiles file in effect.

    """
    environ = os.environ if environ is None else environ
    return environ.setdefault(PROFILE_VARIABLE, str(FASTDDS_PROFILE))


def fastdds_shm_files(shm_dir=_SHM_DIR):
    """
    List Fast DDS shared-memory files.

    Parameters
    ----------
    shm_dir : path-like, optional
        Directory to look in, ``/dev/shm`` by default.

    Returns
    -------
    set of pathlib.Path
        Segment, lock and semaphore files Fast DDS creates.

    """
    shm_dir = Path(shm_dir)
    if not shm_dir.is_dir():
        return set()
    return {p for p in shm_dir.iterdir() if p.name.startswith(_SHM_PREFIXES)}


def _files_in_use():
    """Return the /dev/shm paths some process on this machine has open or mapped."""
    used = set()
    for proc in Path('/proc').iterdir():
        if not proc.name.isdigit():
            continue
        try:
            for fd in (proc / 'fd').iterdir():
                try:
                    target = os.readlink(fd)
                except OSError:
                    continue
                if target.startswith('/dev/shm/'):
                    used.add(target)
            with open(proc / 'maps', encoding='utf-8', errors='replace') as maps:
                for line in maps:
                    idx = line.find('/dev/shm/')
                    if idx >= 0:
                        used.add(line[idx:].split(' (deleted)')[0].strip())
        except (OSError, PermissionError):
            continue
    return used


def _segment_of(path):
    """
    Return the segment a lock (``*_el``, ``*_sl``) or semaphore (``sem.*_mutex``) file guards.

    Those files belong to their segment and must stay while the segment is in use.
    """
    name = path.name
    if name.startswith('sem.') and name.endswith('_mutex'):
        name = name[len('sem.'):-len('_mutex')]
    for suffix in ('_el', '_sl'):
        if name.endswith(suffix):
            name = name[:-len(suffix)]
    return str(path.with_name(name))


def clean_stale_shm(shm_dir=_SHM_DIR):
    """
    Remove Fast DDS shared-memory files that no live process has open or mapped.

    Files of running participants are left alone, so this is safe while other ROS processes
    run on the machine.

    Parameters
    ----------
    shm_dir : path-like, optional
        Directory to clean, ``/dev/shm`` by default.

    Returns
    -------
    list of pathlib.Path
        The files removed.

    """
    in_use = _files_in_use()
    removed = []
    for path in sorted(fastdds_shm_files(shm_dir)):
        if str(path) in in_use or _segment_of(path) in in_use:
            continue
        try:
            path.unlink()
            removed.append(path)
        except FileNotFoundError:
            pass
    return removed


def main(argv=None):
    """Remove stale Fast DDS shm files and print how many went (``python -m``)."""
    removed = clean_stale_shm()
    print(f'removed {len(removed)} stale Fast DDS shm file(s)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
