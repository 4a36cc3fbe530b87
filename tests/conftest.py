import os

import pytest
import torch

from uavbridge.mission import MISSIONS_DIR, load_mission
from uavbridge.policies.checkpoint import checkpoint_meta, save_checkpoint
from uavbridge.policies.nets import actor_net

MISSIONS = sorted(p.stem for p in MISSIONS_DIR.glob("*.yaml"))


@pytest.fixture(params=MISSIONS)
def mission(request):
    return load_mission(request.param)


@pytest.fixture(scope="session", autouse=True)
def _threads():
    torch.set_num_threads(1)


@pytest.fixture()
def ckpt(tmp_path):
    """A valid (untrained) s3 checkpoint."""
    torch.manual_seed(0)
    actor = actor_net([32, 32])
    m = load_mission("s3")
    path = tmp_path / "s3_test.pt"
    save_checkpoint(path, actor, checkpoint_meta(m, "mcddpg", {"beta": "ddp"}, [81, 32, 32, 2],
                                                 0, 0.0, None))
    return path


# Fixtures that run a SITL over loopback sockets in real (wall-clock) time.
_REALTIME_FIXTURES = {"sitl_env", "sitl_factory"}


def pytest_configure(config):
    """Under pytest-xdist each worker draws the ports a SITL streams to from its own part of
    the band, so no other worker's test can pick one a flight here still streams to."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")  # gw0, gw1, …
    if worker:
        from uavbridge.sitl import thread
        lo, hi = thread.PORT_BAND
        width = (hi - lo) // int(os.environ["PYTEST_XDIST_WORKER_COUNT"])
        k = int(worker.removeprefix("gw"))
        thread.PORT_BAND = (lo + k * width, lo + (k + 1) * width)


def pytest_collection_modifyitems(items):
    """Real-time socket tests are ``slow`` (deselect with ``-m "not slow"``)."""
    for item in items:
        if _REALTIME_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
