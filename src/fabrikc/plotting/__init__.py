"""Pictures of robots, solutions and the reaching phases (matplotlib and plotly: the ``plot`` extra).

Compose your own figures with :func:`draw_robot`, :func:`draw_target`, :func:`draw_chain` and
:func:`draw_history` on matplotlib axes; or write files with :func:`plot_solution`,
:func:`animate_phases`, :func:`write_html` and :func:`plot_many`. Importing this module
does not import matplotlib or plotly: a drawing does, with a message naming the install
command when they are missing.
"""

from ._draw import SEGMENT_STYLE, backbone, draw_chain, draw_history, draw_robot, draw_target, install_hint, result_title, virtual_chain
from ._files import animate_path, animate_phases, plot_many, plot_solution
from ._html import HTML_SIZE, write_html, write_path_html
from ._maps import plot_workspace
from ._obstacles import plot_among, rotation_to

__all__ = [
    "plot_among",
    "rotation_to",
    "SEGMENT_STYLE",
    "backbone",
    "virtual_chain",
    "draw_robot",
    "draw_target",
    "draw_history",
    "draw_chain",
    "result_title",
    "install_hint",
    "plot_solution",
    "animate_phases",
    "write_html",
    "write_path_html",
    "animate_path",
    "plot_workspace",
    "HTML_SIZE",
    "plot_many",
]
