import numpy as np
import pytest

from transpressor import Transpressor


def random_designs(n: int, seed: int) -> list[Transpressor]:
    """Random designs in the ranges the issues name."""
    rng = np.random.default_rng(seed)
    return [
        Transpressor(a2=rng.uniform(1, 4), d4=rng.uniform(0.5, 3), a5=rng.uniform(0.1, 1.5), d1=rng.uniform(0, 1))
        for _ in range(n)
    ]


def random_q(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 6))


@pytest.fixture(scope="session")
def robot() -> Transpressor:
    return Transpressor()


@pytest.fixture(scope="session")
def dask_scheduler():
    """Address of a 2-worker dask LocalCluster, shared by the tests that use an existing cluster."""
    from distributed import LocalCluster  # a runtime dependency: no skip if it is missing

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster:
        yield cluster.scheduler_address
