import pytest

from lfpid.robots import load_robot


@pytest.fixture(scope="session")
def robots():
    return {name: load_robot(name) for name in ("franka", "kuka", "laikago")}
