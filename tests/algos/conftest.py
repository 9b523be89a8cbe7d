"""Shared fixtures of the algos tests: one isolated local Ray per test session."""
import pytest


@pytest.fixture(scope="session")
def ray_local():
    import ray
    import torch

    torch.set_num_threads(1)
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()
