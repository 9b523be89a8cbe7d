import pytest
import ray


@pytest.fixture(scope="module")
def ray_local():
    """An isolated 2-CPU Ray cluster for this test module (never attaches to another)."""
    if ray.is_initialized():
        ray.shutdown()
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()
