"""One BLAS thread for a block, and the previous limits back after it."""

import numpy as np
import scipy.linalg  # noqa: F401  (its OpenBLAS is one of those limited)
from threadpoolctl import threadpool_info, threadpool_limits

from brake_campaign.core.blas_threads import one_blas_thread


def _blas_threads():
    return {lib["filepath"]: lib["num_threads"] for lib in threadpool_info()
            if lib["user_api"] == "blas"}


def test_every_blas_library_runs_one_thread_inside_and_its_own_count_after():
    with threadpool_limits(limits=2, user_api="blas"):  # as on a 2-core machine, any machine
        before = _blas_threads()
        assert before and all(n == 2 for n in before.values())
        with one_blas_thread():
            inside = _blas_threads()
            x = np.random.default_rng(0).normal(size=(400, 3))
            coef, *_ = np.linalg.lstsq(x, x @ [1.0, 2.0, 3.0], rcond=None)
        assert _blas_threads() == before
    assert set(inside) == set(before) and all(n == 1 for n in inside.values())
    np.testing.assert_allclose(coef, [1.0, 2.0, 3.0])


def test_a_failing_block_gives_the_limits_back_too():
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        try:
            with one_blas_thread():
                raise KeyError("a run that failed")
        except KeyError:
            pass
        assert _blas_threads() == before
