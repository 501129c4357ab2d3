"""Test set-up: choose the offscreen GL backend before anything imports mujoco."""

from clipnav.sim import gl

gl.configure()


import pytest  # noqa: E402


@pytest.fixture(autouse=True, scope="session")
def _navmap_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Navmap caches of the tests' scenes go to a temporary folder, not ~/.cache."""
    import os

    os.environ["CLIPNAV_CACHE"] = str(tmp_path_factory.mktemp("clipnav-cache"))
