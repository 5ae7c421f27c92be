"""Layers the tests fly by `py:layers:NAME`, in-process and in agent processes."""

import numpy as np


def passthrough(inp):
    """u_nom unchanged: must fly exactly as `none`."""
    return inp.u_nom


def raises(inp):
    if inp.nearest is not None:
        raise ValueError("the layer gave up")
    return None


def nan(inp):
    return np.array([np.nan, 0.0, 0.0]) if inp.nearest is not None else None


def two(inp):
    return np.zeros(2)
