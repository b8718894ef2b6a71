"""The book's one figure style: a colour-blind-safe palette, opaque backgrounds, readable sizes.

Every figure function of `lfpid.book.plots` draws inside `styled`, so a figure looks the same whatever
the kernel's matplotlib defaults are (the inline backend's are transparent, which the theme's dark
mode turns unreadable).
"""
from __future__ import annotations

import functools
from collections.abc import Callable

import matplotlib.pyplot as plt
from cycler import cycler

#: Okabe and Ito's palette (2008), distinguishable under the common colour-vision deficiencies:
#: blue, orange, bluish green, vermillion, reddish purple, sky blue, yellow, black.
PALETTE = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442", "#000000")

STYLE = {
    "axes.prop_cycle": cycler(color=PALETTE),
    "figure.facecolor": "white", "axes.facecolor": "white", "savefig.facecolor": "white",
    "savefig.transparent": False, "figure.dpi": 100,
    "font.size": 10, "axes.titlesize": 10, "axes.labelsize": 10, "legend.fontsize": 9,
    "axes.spines.top": False, "axes.spines.right": False, "image.cmap": "cividis",
}


def styled(func: Callable[..., plt.Figure]) -> Callable[..., plt.Figure]:
    """`func` drawing its figure under `STYLE`."""
    @functools.wraps(func)
    def draw(*args, **kwargs) -> plt.Figure:
        with plt.style.context(STYLE):
            return func(*args, **kwargs)
    return draw
