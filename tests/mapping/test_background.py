"""The process's background threads and the fit's thread limits."""

from __future__ import annotations

import multiprocessing as mp

from threadpoolctl import threadpool_info

from gpnav.mapping.background import background
from gpnav.mapping.sgp import torch_threads


def _square_in_background(x: int) -> int:
    return background().submit(lambda: x * x).result(timeout=30)


def test_one_pool_a_process_that_a_forked_child_replaces() -> None:
    assert background() is background()
    assert background().submit(lambda: 3 * 3).result(timeout=30) == 9
    # a forked child inherits the cached pool but none of its threads: it must make its own
    with mp.get_context("fork").Pool(1) as pool:
        assert pool.apply(_square_in_background, (7,)) == 49


def _blas_threads() -> set[int]:
    return {pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"}


def test_torch_threads_limits_the_blas_threads_and_restores_them() -> None:
    before = _blas_threads()
    with torch_threads(1):
        assert _blas_threads() == {1}
    assert _blas_threads() == before
    with torch_threads(0):  # 0 leaves them as they are
        assert _blas_threads() == before
