# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""package.xml, setup.py and the installed console scripts agree with each other."""

import configparser
import importlib
from importlib import metadata
import os
from pathlib import Path
import runpy
import sys
import xml.etree.ElementTree as ET

import pytest
import setuptools

ROOT = Path(__file__).resolve().parents[1]

# package.xml rosdep keys of the Python dependencies, by the PyPI name setup.py uses.
ROSDEP_KEYS = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'pyyaml': 'python3-yaml',
    'mcap': 'python3-mcap',
    'matplotlib': 'python3-matplotlib',
}


def _setup_kwargs():
    """Run setup.py with setuptools.setup() replaced, and return the arguments it was given."""
    captured = {}
    original = setuptools.setup
    cwd = os.getcwd()
    setuptools.setup = lambda **kwargs: captured.update(kwargs)
    try:
        os.chdir(ROOT)  # setup.py globs data files relative to the package root
        runpy.run_path(str(ROOT / 'setup.py'), run_name='__main__')
    finally:
        setuptools.setup = original
        os.chdir(cwd)
    return captured


@pytest.fixture(scope='module')
def package_xml():
    return ET.parse(ROOT / 'package.xml').getroot()


@pytest.fixture(scope='module')
def setup_kwargs():
    return _setup_kwargs()


def test_package_xml_is_format_3_ament_python(package_xml):
    assert package_xml.get('format') == '3'
    assert package_xml.findtext('export/build_type') == 'ament_python'
    assert package_xml.findtext('name') == 'mtc_planner'
    assert package_xml.findtext('license')


def test_name_version_and_license_agree(package_xml, setup_kwargs):
    assert setup_kwargs['name'] == package_xml.findtext('name')
    assert setup_kwargs['version'] == package_xml.findtext('version')
    assert setup_kwargs['license'] == package_xml.findtext('license')
    assert metadata.version('mtc_planner') == setup_kwargs['version']


def test_python_dependencies_agree(package_xml, setup_kwargs):
    exec_deps = {e.text for e in package_xml.findall('exec_depend')}
    required = {r.split('[')[0].lower() for r in setup_kwargs['install_requires']}
    for pypi_name, rosdep_key in ROSDEP_KEYS.items():
        if pypi_name in required or pypi_name in str(setup_kwargs['extras_require']):
            assert rosdep_key in exec_deps, f'{pypi_name} in setup.py but not package.xml'
        if rosdep_key in exec_deps:
            assert pypi_name in required or pypi_name in str(setup_kwargs['extras_require'])
    test_deps = {e.text for e in package_xml.findall('test_depend')}
    assert 'python3-pytest' in test_deps
    assert {'pytest', 'hypothesis'} <= set(setup_kwargs['extras_require']['test'])


def test_interface_package_is_an_exec_dependency(package_xml):
    assert 'mtc_planner_msgs' in {e.text for e in package_xml.findall('exec_depend')}


def test_setup_cfg_installs_scripts_where_ros2_run_looks():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / 'setup.cfg')
    assert cfg['develop']['script_dir'] == '$base/lib/mtc_planner'
    assert cfg['install']['install_scripts'] == '$base/lib/mtc_planner'
    assert (ROOT / 'resource' / 'mtc_planner').is_file()


def test_console_scripts_match_the_installed_metadata(setup_kwargs):
    declared = {s.split('=')[0].strip(): s.split('=')[1].strip()
                for s in setup_kwargs['entry_points']['console_scripts']}
    installed = {ep.name: ep.value for ep in metadata.entry_points(group='console_scripts')
                 if ep.dist is not None and ep.dist.name.replace('-', '_') == 'mtc_planner'}
    assert declared == installed, 'reinstall the package (make setup) after editing setup.py'


def test_every_console_script_imports(setup_kwargs):
    for spec in setup_kwargs['entry_points']['console_scripts']:
        name, target = (part.strip() for part in spec.split('='))
        module_name, func_name = target.split(':')
        module = importlib.import_module(module_name)
        assert callable(getattr(module, func_name)), name


def test_data_files_exist(setup_kwargs):
    for _, files in setup_kwargs['data_files']:
        for f in files:
            assert (ROOT / f).is_file(), f


def test_every_console_script_is_on_the_venv_path(setup_kwargs):
    """`make setup` puts the scripts in the interpreter's bin/, as the README promises."""
    bindir = Path(sys.executable).parent
    missing = [spec.split('=')[0].strip()
               for spec in setup_kwargs['entry_points']['console_scripts']
               if not (bindir / spec.split('=')[0].strip()).is_file()]
    assert not missing, f'not in {bindir}: {missing}'


def test_ros_comes_by_the_design_cards_meta_packages(setup_kwargs):
    """requirements.txt and setup.py name ros-jazzy-*, whose pins are the Jazzy wheels."""
    pins = {}
    for line in (ROOT / 'requirements.txt').read_text().splitlines():
        line = line.split('#')[0].strip()
        if '==' in line:
            name, version = line.split('==')
            pins[name.split('[')[0].lower()] = version
    assert pins['ros-jazzy-rclpy'] == pins['ros-rclpy'] == '7.1.6'
    assert pins['ros-jazzy-common-interfaces'] == pins['ros-common-interfaces'] == '5.3.6'
    assert {r.split('[')[0] for r in setup_kwargs['extras_require']['ros']} == {
        'ros-jazzy-rclpy', 'ros-jazzy-common-interfaces'}
    # The installed meta-packages require exactly the pinned wheels (no Kilted mixed in).
    assert 'ros-rclpy==7.1.6' in metadata.requires('ros-jazzy-rclpy')
    assert 'ros-common-interfaces==5.3.6' in metadata.requires('ros-jazzy-common-interfaces')
    assert metadata.version('ros-rclpy') == '7.1.6'
