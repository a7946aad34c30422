"""Test-wide settings: property tests draw the same examples on every run (CI must not be flaky), and
BLAS runs on one thread."""
import pytest
from hypothesis import settings
from threadpoolctl import threadpool_limits

settings.register_profile("project", derandomize=True, print_blob=True)
settings.load_profile("project")


@pytest.fixture(autouse=True, scope="session")
def _one_blas_thread():
    """Every test runs with one BLAS thread, so no result depends on the machine's thread count (the
    model layer limits its own entry points too, see core/threads.py)."""
    with threadpool_limits(1, user_api="blas"):
        yield
