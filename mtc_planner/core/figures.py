# Copyright 2026 mtc_planner developers
# SPDX-License-Identifier: Apache-2.0
"""
The registry of the reproduced figures: key, progress label and computing function.

:data:`FIGURES` lists the figures of :mod:`~mtc_planner.core.figures_uno` and
:mod:`~mtc_planner.core.figures_flash` in README order.
:class:`~mtc_planner.core.reproduction.Reproduction` imports it when it computes a figure
rather than at import, since the figure modules import :mod:`~mtc_planner.core.reproduction`
for its records and criteria.
"""

from mtc_planner.core.figures_flash import _double_step, _fh_fig1, _fh_fig10a, _fh_fig11, _fh_vmax
from mtc_planner.core.figures_uno import (_redundant, _sweep, _uno_fig3, _uno_fig4, _uno_fig5,
                                          _uno_fig6, _uno_fig7, _uno_fig9, _uno_fig9_via)

__all__ = ['FIGURES']


FIGURES = {
    'uno_fig3': ('Uno et al. Fig. 3', _uno_fig3),
    'uno_fig4': ('Uno et al. Fig. 4', _uno_fig4),
    'uno_fig5': ('Uno et al. Fig. 5', _uno_fig5),
    'uno_fig6': ('Uno et al. Fig. 6', _uno_fig6),
    'uno_fig7': ('Uno et al. Fig. 7', _uno_fig7),
    'uno_fig9': ('Uno et al. Fig. 9', _uno_fig9),
    'uno_fig9_via': ('Uno et al. Fig. 9, learned via point', _uno_fig9_via),
    'fh_fig1': ('Flash & Hogan Fig. 1', _fh_fig1),
    'fh_fig10a': ('Flash & Hogan Fig. 10A', _fh_fig10a),
    'fh_vmax': ('Flash & Hogan V_max = 1.875 A/t', _fh_vmax),
    'fh_fig11': ('Flash & Hogan Fig. 11', _fh_fig11),
    'sweep': ('Open question: one or two speed peaks', _sweep),
    'double_step': ('Double step (target jump)', _double_step),
    'redundant': ('Open question: the redundant arm', _redundant),
}
"""Figure key to (progress label, computing function), in README order."""
