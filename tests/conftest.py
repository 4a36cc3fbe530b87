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


def pytest_collection_modifyitems(items):
    """Real-time socket tests are ``slow`` (deselect with ``-m "not slow"``). Under
    pytest-xdist (``scripts/test.sh``) the SITL and bridge tests share one worker, one at a
    time: wall-clock flights beside each other would race for the cores and for ports."""
    for item in items:
        if _REALTIME_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
        if {"sitl", "bridge"} & set(item.path.parts):
            item.add_marker(pytest.mark.xdist_group("realtime"))
