"""Pictures of a workspace map: dexterity in slices (.png/.svg) and as a 3-D view (.html)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .._errors import InputError
from ._draw import install_hint, mpl
from ._html import HTML_SIZE

__all__ = ["plot_workspace"]


def plot_workspace(wmap: Any, path: str | os.PathLike[str]) -> None:
    """Write a :class:`~fabrikc.WorkspaceMap`'s dexterity: three slices through the base
    (.png or .svg), or a self-contained 3-D view of the reachable voxels (.html)."""
    ext = Path(path).suffix.lower()
    if ext == ".html":
        _html(wmap, path)
    elif ext in (".png", ".svg"):
        _slices(wmap, path)
    else:
        raise InputError(f"--plot must end in .png, .svg or .html, got {Path(path).name!r}", location="--plot")


def _slices(wmap: Any, path: str | os.PathLike[str]) -> None:
    Figure, Canvas = mpl()
    fig = Figure(figsize=(15.0, 5.2), dpi=100)
    Canvas(fig)
    base = np.asarray(wmap.robot.base_position, dtype=float)
    mid = np.clip(np.round((base - wmap.origin) / wmap.voxel).astype(int), 0, np.array(wmap.shape) - 1)
    lo = wmap.origin - 0.5 * wmap.voxel
    hi = lo + wmap.voxel * np.array(wmap.shape)
    units = wmap.robot.units
    views = [("x", "z", wmap.dexterity[:, mid[1], :], 0, 2, f"y = {base[1]:g} {units}"),
             ("y", "z", wmap.dexterity[mid[0], :, :], 1, 2, f"x = {base[0]:g} {units}"),
             ("x", "y", wmap.dexterity[:, :, min(mid[2] + wmap.shape[2] // 4, wmap.shape[2] - 1)], 0, 1, "a quarter reach above the base")]
    image = None
    for k, (a, b, values, i, j, where) in enumerate(views):
        ax = fig.add_subplot(1, 3, k + 1)
        shown = np.ma.masked_where(values <= 0.0, values)
        image = ax.imshow(shown.T, origin="lower", extent=(lo[i], hi[i], lo[j], hi[j]), vmin=0.0, vmax=1.0, cmap="viridis")
        ax.set_xlabel(f"{a} ({units})")
        ax.set_ylabel(f"{b} ({units})")
        ax.set_title(f"{a}{b} slice, {where}", fontsize=9)
        ax.set_aspect("equal")
    if image is not None:
        fig.colorbar(image, ax=fig.axes, label=f"dexterity (fraction of {wmap.directions.shape[0]} directions)", shrink=0.8)
    fig.suptitle(f"{wmap.robot.name or 'robot'}: workspace, {int(wmap.reachable.sum())} reachable voxels of {wmap.voxel:g} {units}")
    fig.savefig(path)


def _html(wmap: Any, path: str | os.PathLike[str]) -> None:
    try:
        import plotly.graph_objects as go
    except ImportError:  # pragma: no cover
        raise InputError(f"the .html view needs plotly: {install_hint()}") from None
    centers = wmap.centers()[wmap.reachable]
    dex = wmap.dexterity[wmap.reachable]
    units = wmap.robot.units
    fig = go.Figure(go.Scatter3d(x=centers[:, 0], y=centers[:, 1], z=centers[:, 2], mode="markers",
                                 marker={"size": 3, "color": dex, "colorscale": "Viridis", "cmin": 0, "cmax": 1, "opacity": 0.6,
                                         "colorbar": {"title": "dexterity"}}, name="reachable voxels"))
    lo = wmap.origin - 0.5 * wmap.voxel
    hi = lo + wmap.voxel * np.array(wmap.shape)
    axes = {f"{a}axis": {"title": f"{a} ({units})", "range": [lo[i], hi[i]]} for i, a in enumerate("xyz")}
    fig.update_layout(scene={**axes, "aspectmode": "cube", "camera": {"eye": {"x": 1.6, "y": 1.6, "z": 1.0}}},
                      title=f"{wmap.robot.name or 'robot'}: workspace, {int(wmap.reachable.sum())} reachable voxels of {wmap.voxel:g} {units}",
                      width=HTML_SIZE[0], height=HTML_SIZE[1], margin={"l": 10, "r": 10, "t": 50, "b": 10})
    fig.write_html(str(path), include_plotlyjs=True, full_html=True)
