import pytest

from uavbridge.mission import MISSIONS_DIR, load_mission

MISSIONS = sorted(p.stem for p in MISSIONS_DIR.glob("*.yaml"))


@pytest.fixture(params=MISSIONS)
def mission(request):
    return load_mission(request.param)
