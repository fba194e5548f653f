# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
Tests of ``mtc-reproduce`` and of the committed docs/figures.

The reduced run's files, its progress output and README, and a check that the committed
docs/figures were produced by the current code.
"""

import json
from pathlib import Path
import struct

import pytest

from mtc_planner.cli import reproduce
from mtc_planner.core.figures import FIGURES
from mtc_planner.core.reproduction import Reproduction, Settings

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / 'docs' / 'figures'
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
# Sensible PNG sizes: a drawn figure is tens of kB; the docs limit is 300 kB.
MIN_BYTES, MAX_BYTES = 10_000, 300_000


def _png_size(path):
    """Return (width, height) from a PNG's IHDR chunk, checking the signature."""
    data = path.read_bytes()[:24]
    assert data[:8] == PNG_SIGNATURE, path
    assert data[12:16] == b'IHDR', path
    return struct.unpack('>II', data[16:24])


@pytest.fixture(scope='module')
def reduced():
    """Return a reduced reproduction with every figure computed (no drawing)."""
    rep = Reproduction(Settings.reduced())
    rep.run()
    return rep


@pytest.mark.slow
def test_quick_run_writes_figures_summary_and_readme(tmp_path, capsys):
    quick_run = tmp_path
    assert reproduce.main(['--out', str(quick_run), '--quick']) == 0
    lines = capsys.readouterr().out.splitlines()
    # One progress line per figure, numbered, and a completed sweep bar.
    for k, (label, _) in enumerate(FIGURES.values()):
        assert any(line.startswith(f'[{k + 1:2d}/{len(FIGURES)}] {label}') for line in lines)
    assert any('sweep [' in line and '#' * 10 in line for line in lines)
    summary = json.loads((quick_run / 'summary.json').read_text())
    assert summary['settings']['quick'] is True
    for key in FIGURES:
        png = quick_run / f'{key}.png'
        assert MIN_BYTES < png.stat().st_size < MAX_BYTES, png
        width, height = _png_size(png)
        assert 500 <= width <= 1500 and 300 <= height <= 1000, (png, width, height)
        assert summary['figures'][key]['file'] == png.name
    readme = (quick_run / 'README.md').read_text()
    for key in FIGURES:
        assert f'({key}.png)' in readme
    for c in summary['claims']:
        assert c['claim'] in readme
    failing = [c for c in summary['claims'] if not c['holds']]
    assert readme.count('does not hold here') >= len(failing) > 0
    assert f'{summary["claims_hold"]} of {summary["claims_total"]} claims hold' in readme


def test_readme_renders_tables_and_verdicts(reduced):
    summary = reduced.summary({'fh_fig1': 'fh_fig1.png'}, wall_time=1.0)
    text = reproduce.render_readme(summary)
    assert '![Flash & Hogan 1985 Fig. 1](fh_fig1.png)' in text
    assert '| movement | model | C_T (N^2 m^2/s)' in text
    for c in summary['claims']:
        assert c['claim'] in text
    # Every Markdown table row has as many cells as its header.
    block = [ln for ln in text.splitlines() if ln.startswith('| movement | model')][0]
    cells = block.count('|')
    rows = text.split(block)[1].split('\n\n')[0].splitlines()[1:]
    assert rows and all(r.count('|') == cells for r in rows)


@pytest.mark.parametrize('argv, message', [
    (['--quick'], '--out'),
    (['--out', '{file}/sub'], '--out'),
    (['--out', '{dir}', '--dpi', '5'], '--dpi'),
])
def test_usage_errors(tmp_path, capsys, argv, message):
    afile = tmp_path / 'afile'
    afile.write_text('x')
    argv = [a.format(file=afile, dir=tmp_path) for a in argv]
    assert reproduce.main(argv) == reproduce.EXIT_USAGE
    err = capsys.readouterr().err
    assert err.startswith('mtc-reproduce: error:') and message in err


def test_committed_docs_come_from_the_current_code(reduced):
    summary = json.loads((DOCS / 'summary.json').read_text())
    assert summary['settings']['quick'] is False
    assert summary['wall_time_s'] < 300
    for key in FIGURES:
        png = DOCS / summary['figures'][key]['file']
        assert MIN_BYTES < png.stat().st_size < MAX_BYTES, png
        _png_size(png)
    readme = (DOCS / 'README.md').read_text()
    assert readme == reproduce.render_readme(summary)
    # The committed claims are the claims the code makes now (texts do not depend on grids).
    now = [(c['paper'], c['figure'], c['claim']) for c in reduced.summary()['claims']]
    assert [(c['paper'], c['figure'], c['claim']) for c in summary['claims']] == now
