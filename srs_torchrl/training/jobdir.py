"""The job directory and what the runner writes around a job: the directory itself (new, or the
job being resumed, checked against the config), the subgoal series, the git commit, the logger
and TensorBoard's hparams."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

__all__ = ["RESUME_FREE_KEYS", "git_commit", "in_submitit_job", "job_directory", "log_hparams", "make_logger",
           "resume_target", "threshold_text", "write_series_csv"]

#: Keys that may differ between a job and its resumption (they do not change the results).
RESUME_FREE_KEYS = ("output_dir", "resume", "progress", "checkpoint_interval_s", "threads", "logger")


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


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def in_submitit_job() -> bool:
    """Whether this process runs a submitit job (Hydra's ``submitit_slurm``/``submitit_local``
    launchers): submitit's job scripts export ``SUBMITIT_EXECUTOR``."""
    return bool(os.environ.get("SUBMITIT_EXECUTOR"))


def resume_target(cfg: DictConfig) -> str | None:
    """The job directory ``cfg.resume`` continues, or None for a new job. ``resume=auto`` (what a
    submitit job does when ``resume`` is not given: a requeued job runs with its first overrides)
    continues the job's own ``output_dir`` if that holds an unfinished job's checkpoint."""
    resume = cfg.resume
    if resume is None and in_submitit_job():
        resume = "auto"
    if resume != "auto":
        return resume
    out = Path(cfg.output_dir)
    unfinished = (out / "ckpt" / "last.pt").is_file() and not (out / "summary.json").is_file()
    return str(out) if unfinished else None


def job_directory(cfg: DictConfig) -> Path:
    """Where the job writes: a new directory, or the job being resumed (checked against cfg);
    :func:`resume_target` says which."""
    import yaml

    resume = resume_target(cfg)
    if resume is None:
        out = Path(cfg.output_dir)
        if any((out / name).exists() for name in ("summary.json", "episodes.csv", "epochs.csv", "ckpt")):
            raise ValueError(f"{out} already holds a job: refusing to overwrite it (resume={out} continues it)")
        return out
    out = Path(resume)
    if not (out / "config.yaml").is_file() or not (out / "ckpt" / "last.pt").is_file():
        raise ValueError(f"resume={resume}: not a job directory with a checkpoint "
                         "(expected config.yaml and ckpt/last.pt in it)")
    if (out / "summary.json").is_file():
        raise ValueError(f"resume={resume}: that job has already finished (summary.json exists)")
    saved = _flat(yaml.safe_load((out / "config.yaml").read_text()))
    current = _flat(OmegaConf.to_container(cfg, resolve=True))
    free = lambda k: k.split(".")[0] in RESUME_FREE_KEYS  # noqa: E731
    diff = sorted(k for k in set(saved) | set(current) if not free(k) and saved.get(k) != current.get(k))
    if diff:
        shown = ", ".join(f"{k}: job {saved.get(k)!r} vs now {current.get(k)!r}" for k in diff[:5])
        raise ValueError(f"resume={resume} belongs to another config ({shown}); give the job's own overrides")
    return out
