"""Test-run set-up shared by every folder.

Under pytest-xdist (``python -m pytest -n auto``, the README's test command) each
test file goes to one worker as a whole: Taichi compiles the kernels of every new
World, so a file's module-scoped worlds must be built once, in one process.  The
files that share the session-scoped deposition runs (``tests/physics/conftest.py``,
``settled``) travel together for the same reason.
"""
try:
    from xdist.scheduler import LoadScopeScheduling
except ImportError:      # plain pytest: nothing to schedule
    LoadScopeScheduling = None

# files that use the same session-scoped fixture: one scheduling unit
SHARED_SCOPES = {
    "tests/physics/test_settle.py": "settled deposition runs",
    "tests/physics/test_determinism.py": "settled deposition runs",
    "tests/physics/test_rolling.py": "settled deposition runs",
}

if LoadScopeScheduling is not None:
    class _FileScheduling(LoadScopeScheduling):
        """Whole files (or groups of files sharing a session fixture) per worker."""

        def _split_scope(self, nodeid: str) -> str:
            path = nodeid.split("::", 1)[0]
            return SHARED_SCOPES.get(path, path)

    def pytest_xdist_make_scheduler(config, log):
        return _FileScheduling(config, log)
