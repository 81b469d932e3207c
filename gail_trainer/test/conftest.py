"""Fixtures of the trainer tests: the shipped demonstration bags."""
from __future__ import annotations

from pathlib import Path

import pytest

from swarm_interface.workspace import BAG_DIR


def shipped_bag(mission: str) -> Path:
    """The shipped demonstration bag of ``mission`` (``bags/<mission>/demo``)."""
    path = BAG_DIR / mission / "demo"
    if not (path / "metadata.yaml").is_file():
        pytest.fail(f"the shipped demonstration bag {path} is missing "
                    "(make it with swarmgail demo, see bags/README.md)")
    return path


@pytest.fixture(scope="session")
def demo_bag() -> Path:
    """The shipped full-speed demonstration (Random for every robot)."""
    return shipped_bag("full_speed")


@pytest.fixture
def one_torch_thread():
    """Torch on one thread for the test (as the trainer runs), restored after it."""
    import torch as th

    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)
