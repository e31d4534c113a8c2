"""Pictures of designs: the only modarm package that uses matplotlib, and only lazily.

Importing :mod:`modarm.render` does not import matplotlib; the drawing functions of
:mod:`modarm.render.robot` and :mod:`modarm.render.history` import it when called, and
draw on Agg figures (never pyplot, never a window).

- :func:`render_design` ``(result_path, out_png, point=None, task=None)``: the picture of
  a ``modarm.design/1`` result (the paper's Fig. 5 plus the penalty history).
- :func:`figure_design`, :func:`draw_design`, :func:`draw_history`: the pieces, for use
  on your own figures.
"""

from __future__ import annotations

__all__ = ["draw_design", "draw_history", "figure_design", "normalize_history",
           "render_design"]


def __getattr__(name):  # lazy: no matplotlib (nor numba) at import
    if name in ("draw_design", "figure_design", "render_design"):
        from modarm.render import robot

        return getattr(robot, name)
    if name in ("draw_history", "normalize_history"):
        from modarm.render import history

        return getattr(history, name)
    raise AttributeError(f"module 'modarm.render' has no attribute {name!r}")
