import os
import tempfile

os.environ.setdefault("MPLBACKEND", "Agg")
# tests never read or write the user's gamma_c cache: a default table, if a test needs one,
# is built once per session in a temporary directory
os.environ["ATL_OCP_CACHE"] = tempfile.mkdtemp(prefix="atl_ocp_test_cache_")
