import pytest
import torch

from uavbridge.mission import load_mission
from uavbridge.policies.common import actor_net, checkpoint_meta, save_checkpoint


@pytest.fixture(scope="session", autouse=True)
def _threads():
    torch.set_num_threads(1)


def small_args(tmp_path, **kw):
    """A tiny MCDDPG configuration: a few hundred env-steps, seconds of CPU."""
    from uavbridge.policies.mcddpg import Args
    a = Args(mission="s3", seed=0, envs=8, env_steps=512, beta="ddp", threads=1,
             actor_hidden=[32, 32], critic_hidden=[32, 32], buffer_size=3000, batch_size=48,
             learning_starts=64, eval_every_s=1e9, eval_episodes=8, checkpoint_every_s=1e9,
             log_every_s=0.0, out=str(tmp_path / "p.pt"), run_dir=str(tmp_path / "run"),
             progress=False)
    for k, v in kw.items():
        setattr(a, k, v)
    return a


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
