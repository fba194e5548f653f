# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""The repository builds with colcon as the README tells a ROS 2 user, and runs from install/."""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)

pytestmark = [pytest.mark.slow, pytest.mark.colcon]


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    """Build both packages with colcon into a temporary folder; return the install space."""
    colcon = shutil.which('colcon', path=f'{VENV / "bin"}:{os.environ.get("PATH", "")}')
    if colcon is None:
        pytest.fail('colcon is not installed: run `make setup`')
    base = tmp_path_factory.mktemp('colcon')
    env = dict(os.environ, AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV))
    cmd = [
        colcon, '--log-base', str(base / 'log'), 'build',
        '--base-paths', str(ROOT), str(ROOT / 'msg_defs'),
        '--build-base', str(base / 'build'), '--install-base', str(base / 'install'),
        '--cmake-args', '-G', 'Ninja', '-DBUILD_TESTING=OFF',
        f'-DPython3_EXECUTABLE={sys.executable}',
        # Only needed against the PyPI wheels (see the file): a stock ROS install omits it.
        f'-DCMAKE_PROJECT_INCLUDE={ROOT / "msg_defs/cmake/ros_wheels_fixup.cmake"}',
    ]
    proc = subprocess.run(cmd, cwd=base, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return base / 'install'


def _in_install_space(install, command):
    """Run a shell command after sourcing the install space's setup.sh, as a user would."""
    env = {k: v for k, v in os.environ.items() if k not in ('PYTHONPATH', 'AMENT_PREFIX_PATH')}
    env['AMENT_PREFIX_PATH'] = str(VENV)  # the underlay: the ROS wheels
    script = f'. "{install}/setup.sh" && {command}'
    # Run from the install space, so the source tree is not on sys.path by way of the cwd.
    return subprocess.run(['bash', '-c', script], env=env, cwd=install, capture_output=True,
                          text=True, timeout=120)


def test_both_packages_are_installed(colcon_install):
    for pkg in ('mtc_planner', 'mtc_planner_msgs'):
        assert (colcon_install / pkg / 'share' / pkg / 'package.xml').is_file()
    assert (colcon_install / 'mtc_planner' / 'share' / 'ament_index' / 'resource_index' /
            'packages' / 'mtc_planner').is_file()


def test_python_packages_come_from_the_install_space(colcon_install):
    proc = _in_install_space(colcon_install, (
        f'{sys.executable} -c "import mtc_planner, mtc_planner_msgs.msg as m; '
        'print(mtc_planner.__file__); print(m.__file__); print(m.PlanRequest().model)"'))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith(str(colcon_install / 'mtc_planner'))
    assert lines[1].startswith(str(colcon_install / 'mtc_planner_msgs'))


def test_console_script_runs_from_lib_package_dir(colcon_install):
    script = colcon_install / 'mtc_planner' / 'lib' / 'mtc_planner' / 'mtc-plan'
    assert script.is_file(), 'ros2 run looks for executables in lib/<package>/'
    proc = _in_install_space(colcon_install, f'"{script}" --model min-jerk --start 0.1 0.3 '
                                             '--goal -0.1 0.45 --duration 0.5')
    assert proc.returncode == 0, proc.stderr
    assert '"model"' in proc.stdout
