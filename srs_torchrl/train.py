"""``python -m srs_torchrl.train [overrides]``: one training job from the Hydra config tree.

    python -m srs_torchrl.train                                  # the paper's four-rooms HSRS job
    python -m srs_torchrl.train shaping=none runs=10 episodes=200
    python -m srs_torchrl.train -m shaping=none,hsrs,rsrs,nrs    # the method comparison
    python -m srs_torchrl.train env=pickplace shaping=hsrs       # pick-and-place: DDPG, 10 runs x 200 epochs
"""
from __future__ import annotations

import json
import logging
import subprocess
import sys
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf

from srs_torchrl.config import register_configs
from srs_torchrl.metrics import summarize_runs
from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.checkpoint import Checkpointer, Interrupted, NonFiniteError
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


def log_hparams(logger, cfg: DictConfig, summary: dict, asymptotic_key: str) -> None:
    """The job's config beside its measures in TensorBoard's HPARAMS tab."""
    nan = float("nan")
    metrics = {f"hparam/{asymptotic_key}": summary[asymptotic_key]["mean"] if summary[asymptotic_key]["mean"]
               is not None else nan}
    for thr, v in summary["time_to_threshold"].items():
        metrics[f"hparam/time_to_threshold_{thr}"] = nan if v["mean"] is None else v["mean"]
    logger.experiment.add_hparams(flat_hparams(cfg), metrics, run_name=".")
    logger.experiment.flush()


def threshold_text(summary: dict) -> str:
    return ", ".join(f"{k}: {v['mean'] if v['mean'] is None else round(v['mean'], 2)} ({v['never_reached']} never)"
                     for k, v in summary["time_to_threshold"].items())


def make_logger(cfg: DictConfig, out: Path):
    if cfg.logger.name == "none":
        return None
    if cfg.logger.name == "tensorboard":
        from torchrl.record.loggers import TensorboardLogger

        return TensorboardLogger(exp_name="tb", log_dir=str(out))
    raise ValueError(f"logger.name={cfg.logger.name!r}: expected tensorboard or none")


#: Keys that may differ between a job and its resumption (they do not change the results).
RESUME_FREE_KEYS = ("output_dir", "resume", "progress", "checkpoint_interval_s", "threads", "logger")


def check_config(cfg: DictConfig) -> None:
    """Value checks that types alone do not catch; each message names the key."""
    import math

    for key in ("shaping.eta", "agent.lr", "agent.gamma"):
        value = OmegaConf.select(cfg, key)
        if value is not None and (not math.isfinite(float(value)) or float(value) < 0):
            raise ValueError(f"{key}={value}: expected a finite number >= 0")
    thresholds = list(cfg.env.metrics.thresholds)
    if not thresholds or any(not (float(t) > 0 and math.isfinite(float(t))) for t in thresholds):
        raise ValueError(f"env.metrics.thresholds={thresholds}: expected a non-empty list of positive numbers")
    for key in ("runs", "episodes", "threads", "steps_per_batch"):
        if OmegaConf.select(cfg, key) is not None and int(cfg[key]) < 1:
            raise ValueError(f"{key}={cfg[key]}: expected an integer >= 1")


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def job_directory(cfg: DictConfig) -> Path:
    """Where the job writes: a new directory, or the job being resumed (checked against cfg)."""
    import yaml

    if cfg.resume is None:
        out = Path(cfg.output_dir)
        if any((out / name).exists() for name in ("summary.json", "episodes.csv", "epochs.csv", "ckpt")):
            raise ValueError(f"{out} already holds a job: refusing to overwrite it (resume={out} continues it)")
        return out
    out = Path(cfg.resume)
    if not (out / "config.yaml").is_file() or not (out / "ckpt" / "last.pt").is_file():
        raise ValueError(f"resume={cfg.resume}: not a job directory with a checkpoint "
                         "(expected config.yaml and ckpt/last.pt in it)")
    if (out / "summary.json").is_file():
        raise ValueError(f"resume={cfg.resume}: that job has already finished (summary.json exists)")
    saved = _flat(yaml.safe_load((out / "config.yaml").read_text()))
    current = _flat(OmegaConf.to_container(cfg, resolve=True))
    free = lambda k: k.split(".")[0] in RESUME_FREE_KEYS  # noqa: E731
    diff = sorted(k for k in set(saved) | set(current) if not free(k) and saved.get(k) != current.get(k))
    if diff:
        shown = ", ".join(f"{k}: job {saved.get(k)!r} vs now {current.get(k)!r}" for k in diff[:5])
        raise ValueError(f"resume={cfg.resume} belongs to another config ({shown}); give the job's own overrides")
    return out


def write_partial(trainer: OnlineTrainer, experiment, cfg: DictConfig, out: Path) -> None:
    """On an interrupt: the episodes so far and how far each run got."""
    trainer.episode_log.write_csv(out / "episodes.csv.partial")
    n = experiment.env.batch_size.numel()
    steps = trainer.episode_log.matrix("steps", n, cfg.episodes)
    done = (~torch.isnan(steps)).sum(1)
    m = cfg.env.metrics
    from srs_torchrl.metrics import time_to_threshold

    reached = trainer.episode_log.matrix("terminated", n, cfg.episodes) == 1
    ttt = time_to_threshold(steps, list(m.thresholds), m.smoothing, reached)
    partial = {
        "partial": True, "env_steps": trainer.stats.env_steps, "episodes_finished_per_run": done.tolist(),
        "time_to_threshold_reached_so_far": {f"{t:g}": int((~torch.isnan(ttt[:, j])).sum())
                                             for j, t in enumerate(m.thresholds)},
        "resume": f"python -m srs_torchrl.train <the same overrides> resume={out}",
    }
    (out / "summary_partial.json").write_text(json.dumps(partial, indent=1))


def run(cfg: DictConfig) -> dict:
    """Trains one job and writes its outputs into its job directory; returns the summary."""
    check_config(cfg)
    if cfg.agent.name == "ddpg":  # pickplace: epochs of off-policy learning (run_offpolicy)
        return run_offpolicy(cfg)
    if cfg.episodes is None:
        raise ValueError(f"env={cfg.env.name!r} has no episode budget: give episodes=N")
    out = job_directory(cfg)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)  # the policy's action sampling; the env has its own generator
    experiment = build_experiment(cfg)  # bad subgoals, maps, ... fail here, before any output
    checkpointer = Checkpointer(out, cfg.checkpoint_interval_s)
    resume_state = checkpointer.load() if cfg.resume is not None else None
    if resume_state is None:
        (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
        if experiment.series is not None:
            write_series_csv(experiment, out / "subgoals.csv", cfg.env.name)
    meta = {"seed": cfg.seed, "git_commit": git_commit(), "n_envs": experiment.env.batch_size.numel(),
            "torch": torch.__version__}
    logger = make_logger(cfg, out)
    trainer = OnlineTrainer(experiment, cfg.episodes, cfg.steps_per_batch, logger, cfg.logger.log_interval,
                            cfg.progress)
    try:
        episode_log = trainer.run(checkpointer, resume_state)
    except Interrupted:
        write_partial(trainer, experiment, cfg, out)
        raise
    episode_log.write_csv(out / "episodes.csv")
    (out / "episodes.csv.partial").unlink(missing_ok=True)
    (out / "summary_partial.json").unlink(missing_ok=True)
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
        log_hparams(logger, cfg, summary, "asymptotic_steps")
    ttt = threshold_text(summary)
    log.info("%s/%s: %d envs x %d episodes, %d steps in %.1f s (%.0f steps/s); time to threshold %s; "
             "asymptotic %.2f steps; outputs in %s", cfg.env.name, cfg.shaping.name, meta["n_envs"], cfg.episodes,
             trainer.stats.env_steps, trainer.stats.wall_s, summary["steps_per_second"], ttt,
             summary["asymptotic_steps"]["mean"], out)
    return summary


def run_offpolicy(cfg: DictConfig) -> dict:
    """An epoch-budget job (pickplace: DDPG): writes config.yaml, subgoals.json, epochs.csv,
    summary.json (over the test success rate per epoch) and tb/ into the job directory."""
    from srs_torchrl.metrics import summarize_success
    from srs_torchrl.training.offpolicy import OffPolicyTrainer

    if cfg.episodes is not None:
        raise ValueError(f"env={cfg.env.name!r} counts epochs, not episodes: give epochs=N "
                         f"(got episodes={cfg.episodes})")
    if cfg.epochs is None or cfg.epochs < 1:
        raise ValueError(f"epochs={cfg.epochs}: expected an integer >= 1")
    out = job_directory(cfg)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)  # networks' initialisation and exploration noise; the envs have their own
    x = build_experiment(cfg)
    checkpointer = Checkpointer(out, cfg.checkpoint_interval_s)
    try:
        resume_state = checkpointer.load() if cfg.resume is not None else None
        if resume_state is None:
            (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
            if x.subgoals is not None:
                (out / "subgoals.json").write_text(json.dumps(x.subgoals, indent=1))
        meta = {"seed": cfg.seed, "git_commit": git_commit(), "n_envs": x.env.batch_size.numel(), "runs": x.runs,
                "workers": x.workers, "torch": torch.__version__}
        logger = make_logger(cfg, out)
        ag = cfg.agent
        trainer = OffPolicyTrainer(x, cfg.epochs, ag.cycles, ag.rollouts_per_cycle, ag.batches, ag.test_rollouts,
                                   logger, cfg.progress)
        try:
            epoch_log = trainer.run(checkpointer, resume_state)
        except Interrupted:
            trainer.epoch_log.write_csv(out / "epochs.csv.partial")
            done = max((r["epoch"] for r in trainer.epoch_log.rows), default=0)
            partial = {"partial": True, "epochs_finished": done, "env_steps": trainer.stats.env_steps,
                       "resume": f"python -m srs_torchrl.train <the same overrides> resume={out}"}
            (out / "summary_partial.json").write_text(json.dumps(partial, indent=1))
            raise
    finally:
        x.env.close()
    epoch_log.write_csv(out / "epochs.csv")
    (out / "epochs.csv.partial").unlink(missing_ok=True)
    (out / "summary_partial.json").unlink(missing_ok=True)
    for chunk in checkpointer.dir.glob("buffer_*.pt"):  # replay memory (GBs at paper scale): a finished job
        chunk.unlink()                                  # cannot be resumed, so it is not needed any more
    measured = "test_success_rate" if ag.test_rollouts > 0 else "success_rate"
    rates = epoch_log.matrix(measured, x.runs, cfg.epochs)
    m = cfg.env.metrics
    summary = summarize_success(rates, x.series_labels, list(m.thresholds), m.asymptotic_window)
    st = trainer.stats
    summary.update(
        method=cfg.shaping.name, env=cfg.env.name, measured=measured, env_steps=st.env_steps,
        train_env_steps_per_run=st.train_env_steps // x.runs, gradient_steps=st.gradient_steps, wall_s=st.wall_s,
        steps_per_second=st.env_steps / max(st.wall_s, 1e-9),
        time_s={"rollouts": st.rollout_s, "learning": st.learn_s, "tests": st.test_s},
        subgoals_per_episode=epoch_log.matrix("subgoals", x.runs, cfg.epochs).mean(0).tolist(),
        success_rate_curve=rates.mean(0).tolist(), **meta,
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    if logger is not None:
        for e in range(rates.shape[1]):
            logger.log_scalar(f"curves/{measured}_mean", rates[:, e].mean().item(), step=e + 1)
        log_hparams(logger, cfg, summary, "asymptotic_success_rate")
    ttt = threshold_text(summary)
    log.info("%s/%s: %d runs x %d workers x %d epochs, %d env steps in %.1f s (%.0f steps/s); epochs to a "
             "%s of %s; asymptotic %.2f (%s); outputs in %s", cfg.env.name, cfg.shaping.name, x.runs, x.workers,
             cfg.epochs, st.env_steps, st.wall_s, summary["steps_per_second"], measured, ttt,
             summary["asymptotic_success_rate"]["mean"], summary["asymptotic_window"], out)
    return summary


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(cfg: DictConfig) -> float:
    try:
        summary = run(cfg)
    except (ValueError, NonFiniteError) as e:
        log.error("%s", e)
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    except Interrupted as e:
        log.warning("%s", e)
        print(f"interrupted: {e}", file=sys.stderr)
        sys.exit(130)
    return summary["asymptotic_steps" if "asymptotic_steps" in summary else "asymptotic_success_rate"]["mean"]


if __name__ == "__main__":
    main()
