"""The DDPG + HER learner and the hindsight sampler on a GPU (``device=cuda``): skipped without CUDA.

The Fetch simulation stays on the CPU (MuJoCo); ``device=cuda`` puts the env's tensordicts, the
networks, the normaliser, the replay storage and the sampled batches on the GPU."""
import pytest
import torch
from entrypoints import run_ok

pytest.importorskip("gymnasium_robotics")
pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")

TINY = ["runs=1", "epochs=2", "env.workers=2", "env.parallel=false", "agent.cycles=2", "agent.batches=2",
        "agent.test_rollouts=1", "agent.buffer_size=1000", "agent.batch_size=32", "progress=false", "logger=none"]


def test_fetchpush_her_job_runs_on_cuda(tmp_path):
    run_ok("srs_torchrl.train", "env=fetchpush", "device=cuda", *TINY, f"hydra.run.dir={tmp_path}")
    assert (tmp_path / "epochs.csv").is_file() and (tmp_path / "summary.json").is_file()


def test_hindsight_sample_on_cuda():
    from hydra import compose, initialize_config_dir

    from srs_torchrl.config import register_configs
    from srs_torchrl.train import CONF_DIR
    from srs_torchrl.training.domains.fetch.build import build_fetch_experiment
    from srs_torchrl.training.offpolicy import OffPolicyTrainer

    register_configs()
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("config", overrides=["env=fetchpush", "device=cuda", *TINY[:-2]])
    x = build_fetch_experiment(cfg)
    try:
        trainer = OffPolicyTrainer(x, 1, 1, 1, 1, 1)
        trainer.run()
        batch = trainer.sample()
        assert batch.device.type == "cuda" and batch["desired_goal"].is_cuda and batch["next", "reward"].is_cuda
        assert next(x.loss.parameters()).is_cuda
    finally:
        x.env.close()
