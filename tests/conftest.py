import os
import tempfile

os.environ.setdefault("MPLBACKEND", "Agg")
# as the command line does: one OpenBLAS thread unless chosen, set before NumPy loads (the stability
# tests' small dense algebra ran 2-3 times slower on threads on this busy machine)
from atl_ocp.cli import limit_blas_threads  # noqa: E402  (imports no NumPy)

limit_blas_threads()
# tests never read or write the user's gamma_c cache: a default table, if a test needs one,
# is built once per session in a temporary directory
_CACHE = os.environ["ATL_OCP_CACHE"] = tempfile.mkdtemp(prefix="atl_ocp_test_cache_")


def pytest_sessionfinish(session, exitstatus):
    """Remove the session's cache (its CasADi builds and tables, some 200 MB) when the run ends."""
    import shutil

    shutil.rmtree(_CACHE, ignore_errors=True)
