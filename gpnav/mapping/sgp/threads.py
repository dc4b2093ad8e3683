"""Thread counts of the fit and the prediction: torch's (its elementwise exp, ``kernel._exp``)
and the BLAS libraries' (NumPy's and SciPy's OpenBLAS, the bound's and posterior's products)."""

from __future__ import annotations

import functools
from collections.abc import Iterator
from contextlib import contextmanager

import torch
from threadpoolctl import ThreadpoolController


@contextmanager
def torch_threads(count: int) -> Iterator[None]:
    """Run the block with ``count`` torch threads and as many BLAS threads (NumPy's and SciPy's
    OpenBLAS; 0: both unchanged), restoring the settings after."""
    previous = torch.get_num_threads()
    if count > 0 and count != previous:
        torch.set_num_threads(count)
    try:
        if count > 0:
            with _blas_threads().limit(limits=count, user_api="blas"):
                yield
        else:
            yield
    finally:
        if torch.get_num_threads() != previous:
            torch.set_num_threads(previous)


@functools.cache
def _blas_threads() -> ThreadpoolController:
    """The BLAS libraries loaded in this process (scanned once: 1 ms)."""
    return ThreadpoolController()
