"""The robot live in the browser (viser: the ``view`` extra): ``fabrikc view ROBOT.toml``.

Importing this package does not import viser; :class:`Viewer` does, with a message naming
the install command when it is missing.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Viewer", "install_hint"]


def install_hint() -> str:
    """How to install the view extra: from this checkout if fabrikc runs from one, else from PyPI."""
    from ..plotting import install_hint as plot_hint

    hint: str = plot_hint()
    return hint.replace("[plot]", "[view]")


def __getattr__(name: str) -> Any:
    if name == "Viewer":
        try:
            import viser  # noqa: F401
        except ImportError:
            from .._errors import InputError

            raise InputError(f"fabrikc view needs viser: {install_hint()}") from None
        from ._app import Viewer

        return Viewer
    raise AttributeError(f"module 'fabrikc.viewer' has no attribute {name!r}")
