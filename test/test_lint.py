# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The four linters of an ament_python package, run as tests.

flake8 and pep257 are the ROS 2 Jazzy linters themselves (ament_flake8, ament_pep257). The
copyright and xmllint checks are written here because ament_copyright and ament_xmllint have no
Jazzy wheel; they check what those tools check for this repository.
"""

import os
from pathlib import Path
import xml.etree.ElementTree as ET

import pytest

ROOT = Path(__file__).resolve().parents[1]
PY_DIRS = [d for d in ('mtc_planner', 'test', 'bench', 'launch', 'tools') if (ROOT / d).is_dir()]
LICENSE_LINE = 'SPDX-License-Identifier: Apache-2.0'

pytestmark = pytest.mark.linter


def _python_files():
    files = [ROOT / 'setup.py']
    for d in PY_DIRS:
        files += sorted(p for p in (ROOT / d).rglob('*.py') if '__pycache__' not in p.parts)
    return files


def test_flake8():
    from ament_flake8.main import main_with_errors
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        rc, errors = main_with_errors(argv=['setup.py', *PY_DIRS])
    finally:
        os.chdir(cwd)
    assert rc == 0, f'found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)


def test_pep257():
    from ament_pep257.main import main
    rc = main(argv=[str(ROOT / d) for d in PY_DIRS])
    assert rc == 0, 'found docstring style errors'


def test_copyright():
    missing = [str(p.relative_to(ROOT)) for p in _python_files()
               if p.stat().st_size and LICENSE_LINE not in p.read_text()[:400]]
    assert not missing, f'files without "{LICENSE_LINE}" in their header: {missing}'


@pytest.mark.parametrize('path', ['package.xml', 'msg_defs/package.xml'])
def test_xmllint(path):
    root = ET.parse(ROOT / path).getroot()
    assert root.tag == 'package' and root.get('format') == '3'
    for tag in ('name', 'version', 'description', 'maintainer', 'license'):
        assert (root.findtext(tag) or '').strip(), f'{path}: <{tag}> missing or empty'
    assert root.find('maintainer').get('email')
    order = [child.tag for child in root]
    assert order[:3] == ['name', 'version', 'description'], f'{path}: REP 149 element order'
    assert order[-1] == 'export', f'{path}: <export> must come last'
