"""Shared by the MCDDPG tests (a module, not conftest: tests/sitl has its own conftest)."""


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


def unpriced_s3(tmp_path) -> str:
    """s3 without its env's failure price (``rewards.failure_penalty`` 0): the kind of
    mission ``fail_value`` is for. Same name and flight hash as s3."""
    from uavbridge.mission import MISSIONS_DIR
    text = (MISSIONS_DIR / "s3.yaml").read_text()
    assert "failure_penalty: -9.9" in text
    path = tmp_path / "s3_unpriced.yaml"
    path.write_text(text.replace("failure_penalty: -9.9", "failure_penalty: 0"))
    return str(path)
