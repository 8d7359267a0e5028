"""``python -m srs_torchrl.train [overrides]``: one training job from the Hydra config tree.

    python -m srs_torchrl.train                                  # the paper's four-rooms HSRS job
    python -m srs_torchrl.train shaping=none runs=10 episodes=200
    python -m srs_torchrl.train -m shaping=none,hsrs,rsrs,nrs    # the method comparison
"""
from __future__ import annotations

import json
import logging
import subprocess
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from srs_torchrl.config import register_configs
from srs_torchrl.metrics import summarize_runs
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.online import OnlineTrainer

log = logging.getLogger("srs_torchrl.train")
register_configs()
CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=10)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def write_series_csv(experiment, path: Path, domain: str) -> None:
    """The subgoal series the job used, one row per subgoal, in the input CSV schema."""
    from srs_torchrl.shaping.sources import STATE_COLUMNS

    series = experiment.series
    columns = list(STATE_COLUMNS.get(domain, [f"x{i}" for i in range(series.state_dim)]))
    if len(columns) != series.state_dim:
        columns = [f"x{i}" for i in range(series.state_dim)]
    seen = set()
    with path.open("w") as f:
        f.write(",".join(["series", "order", *columns]) + "\n")
        for n in range(series.num_series):
            label = int(series.labels[n])
            if label in seen:
                continue
            seen.add(label)
            for k in range(int(series.lengths[n])):
                values = [f"{v:.10g}" for v in series.centres[n, k].tolist()]
                f.write(",".join([str(label), str(k + 1), *values]) + "\n")


def flat_hparams(cfg: DictConfig) -> dict:
    """The resolved config as flat ``a.b.c -> scalar`` pairs for TensorBoard's hparams tab."""
    out = {}

    def walk(node, prefix):
        for key, value in node.items():
            name = f"{prefix}{key}"
            if isinstance(value, dict):
                walk(value, name + ".")
            elif isinstance(value, (int, float, str, bool)):
                out[name] = value
            else:
                out[name] = str(value)

    walk(OmegaConf.to_container(cfg, resolve=True), "")
    out.pop("output_dir", None)
    return out


def make_logger(cfg: DictConfig, out: Path):
    if cfg.logger.name == "none":
        return None
    if cfg.logger.name == "tensorboard":
        from torchrl.record.loggers import TensorboardLogger

        return TensorboardLogger(exp_name="tb", log_dir=str(out))
    raise ValueError(f"logger.name={cfg.logger.name!r}: expected tensorboard or none")


def run(cfg: DictConfig) -> dict:
    """Trains one job and writes its outputs into ``cfg.output_dir``; returns the summary."""
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.threads < 1:
        raise ValueError(f"threads={cfg.threads} must be >= 1")
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)  # the policy's action sampling; the env has its own generator
    experiment = build_experiment(cfg)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    if experiment.series is not None:
        write_series_csv(experiment, out / "subgoals.csv", cfg.env.name)
    meta = {"seed": cfg.seed, "git_commit": git_commit(), "n_envs": experiment.env.batch_size.numel(),
            "torch": torch.__version__}
    logger = make_logger(cfg, out)
    trainer = OnlineTrainer(experiment, cfg.episodes, cfg.steps_per_batch, logger, cfg.logger.log_interval,
                            cfg.progress)
    episode_log = trainer.run()
    episode_log.write_csv(out / "episodes.csv")
    steps = episode_log.matrix("steps", meta["n_envs"], cfg.episodes)
    reached_goal = episode_log.matrix("terminated", meta["n_envs"], cfg.episodes) == 1
    m = cfg.env.metrics
    summary = summarize_runs(steps, experiment.series_labels, list(m.thresholds), m.smoothing, m.asymptotic_window,
                             reached_goal)
    summary.update(
        method=cfg.shaping.name, env=cfg.env.name, env_steps=trainer.stats.env_steps, wall_s=trainer.stats.wall_s,
        steps_per_second=trainer.stats.env_steps / max(trainer.stats.wall_s, 1e-9), **meta,
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    if logger is not None:
        curve = steps.mean(0)
        sem = steps.std(0) / max(steps.shape[0], 1) ** 0.5 if steps.shape[0] > 1 else torch.zeros_like(curve)
        for e in range(steps.shape[1]):
            logger.log_scalar("curves/episode_steps_mean", curve[e].item(), step=e + 1)
            logger.log_scalar("curves/episode_steps_sem", sem[e].item(), step=e + 1)
        metrics = {"hparam/asymptotic_steps": summary["asymptotic_steps"]["mean"] or float("nan")}
        for thr, v in summary["time_to_threshold"].items():
            metrics[f"hparam/time_to_threshold_{thr}"] = float("nan") if v["mean"] is None else v["mean"]
        logger.experiment.add_hparams(flat_hparams(cfg), metrics, run_name=".")
        logger.experiment.flush()
    ttt = ", ".join(f"{k}: {v['mean'] if v['mean'] is None else round(v['mean'], 2)} "
                    f"({v['never_reached']} never)" for k, v in summary["time_to_threshold"].items())
    log.info("%s/%s: %d envs x %d episodes, %d steps in %.1f s (%.0f steps/s); time to threshold %s; "
             "asymptotic %.2f steps; outputs in %s", cfg.env.name, cfg.shaping.name, meta["n_envs"], cfg.episodes,
             trainer.stats.env_steps, trainer.stats.wall_s, summary["steps_per_second"], ttt,
             summary["asymptotic_steps"]["mean"], out)
    return summary


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> float:
    summary = run(cfg)
    return summary["asymptotic_steps"]["mean"]


if __name__ == "__main__":
    main()
