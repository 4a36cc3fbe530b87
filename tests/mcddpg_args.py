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
