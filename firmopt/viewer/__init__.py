"""Interactive pictures of grasps: ``firmopt view POOL`` and ``fo.view(grasp_or_pool)``.

>>> import firmopt as fo
>>> fig = fo.view(fo.load_grasps("pool.jsonl"), prior="adverse")  # a plotly figure  # doctest: +SKIP
>>> fo.view(grasp, out="grasp.html")  # one self-contained HTML file (plotly.js embedded)  # doctest: +SKIP
"""

from __future__ import annotations

from .figure import CONE_COLORS, GraspScene, grasp_figure, scene_of
from .html import write_html

__all__ = ["view", "grasp_figure", "write_html", "scene_of", "GraspScene", "CONE_COLORS"]


def view(grasp_or_pool, prior="nominal", beta: float = 0.9, *, out=None, **kwargs):
    """The plotly figure of a grasp or a pool (see :func:`grasp_figure`); also written to ``out`` as HTML.

    Parameters
    ----------
    grasp_or_pool : Grasp, sequence of Grasp, or a path to a grasp file
    prior, beta, kwargs
        As in :func:`grasp_figure`.
    out : path, optional
        Write a self-contained HTML file there (no network needed to open it).
    """
    from pathlib import Path

    from ..grasp import load_grasps

    if isinstance(grasp_or_pool, (str, Path)):
        grasp_or_pool = load_grasps(grasp_or_pool)
    fig = grasp_figure(grasp_or_pool, prior, beta, **kwargs)
    if out is not None:
        write_html(fig, out)
    return fig
