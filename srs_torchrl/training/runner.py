"""One job runner: the job directory, config and resume checks, checkpoints, SIGINT and partial
outputs, the summary and the logger, around an engine that only steps and learns.

An episode-budget job (four-rooms, pinball) drives an on-policy engine (``engine=fused``, the
fast path for the built-in domains, or ``engine=collector``, TorchRL's Collector for any env);
an epoch-budget job (pick-and-place) drives the off-policy DDPG trainer.
"""
from __future__ import annotations

import json
import logging
import math
from abc import ABC, abstractmethod

import torch
from omegaconf import DictConfig, OmegaConf

from srs_torchrl.training.builders import build_experiment
from srs_torchrl.training.checkpoint import Checkpointer, Interrupted, NonFiniteError
from srs_torchrl.training.divergence import divergence_hint
from srs_torchrl.training.domains import learner_for
from srs_torchrl.training.domains.checks import finite_rate
from srs_torchrl.training.domains.gym.job import GymJob
from srs_torchrl.training.engines.fused import KERNELS, resolve_kernel
from srs_torchrl.training.jobdir import (  # noqa: F401  (make_logger, job_directory: part of the runner's API)
    RESUME_FREE_KEYS, git_commit, job_directory, log_hparams, make_logger, threshold_text, write_series_csv,
)

__all__ = ["run_job", "check_config", "job_directory", "make_engine", "make_logger", "Job", "EpisodeJob", "EpochJob",
           "JOBS", "RESUME_FREE_KEYS", "ENGINES", "KERNELS"]

log = logging.getLogger("srs_torchrl.train")

#: ``auto``: ``fused`` where the job allows it (the built-in domains' learners), else ``collector``.
ENGINES = ("auto", "fused", "collector")


def check_config(cfg: DictConfig) -> None:
    """Value checks that types alone do not catch; each message names the key."""
    for key in ("shaping.eta", "agent.lr", "agent.gamma"):
        value = OmegaConf.select(cfg, key)
        if value is not None:
            finite_rate(key, value)
    thresholds = list(cfg.env.metrics.thresholds)
    signed = cfg.env.metrics.get("measure") == "return"  # a Gymnasium task's return levels may be <= 0
    if not thresholds or any(not ((signed or float(t) > 0) and math.isfinite(float(t))) for t in thresholds):
        raise ValueError(f"env.metrics.thresholds={thresholds}: expected a non-empty list of "
                         f"{'finite' if signed else 'positive'} numbers")
    if "smoothing" in cfg.env.metrics:  # episode domains: the scoring convention must be one the domain knows
        from srs_torchrl.metrics.conventions import scoring_rule

        scoring_rule(cfg.env.name, cfg.env.metrics)
    for key in ("runs", "episodes", "threads", "steps_per_batch"):
        if OmegaConf.select(cfg, key) is not None and int(cfg[key]) < 1:
            raise ValueError(f"{key}={cfg[key]}: expected an integer >= 1")
    if cfg.engine not in ENGINES:
        raise ValueError(f"engine={cfg.engine!r}: expected one of {ENGINES}")
    resolve_kernel(cfg.kernel, cfg.compile, None)  # a kernel that exists, not numba with compile=true


def make_engine(cfg: DictConfig, experiment, logger=None):
    """The on-policy engine ``cfg.engine`` names (``auto``: the learner's fused engine where it can
    run the job). Whether it can is asked here, once."""
    from srs_torchrl.training.engines import CollectorEngine

    kwargs = dict(logger=logger, log_interval=cfg.logger.log_interval, progress=cfg.progress)
    fused = learner_for(cfg).fused
    why = "the learner has no fused engine" if fused is None else fused.unsupported(experiment)
    if why is None and cfg.steps_per_batch != 1:
        why = f"steps_per_batch={cfg.steps_per_batch} (the fused engine is exact online learning, 1)"
    if cfg.engine == "fused" and why is not None:
        raise ValueError(f"engine=fused cannot run this job: {why}; use engine=collector (or engine=auto)")
    if cfg.engine == "collector" or why is not None:
        if cfg.engine == "auto":
            log.info("engine=auto: the Collector engine (%s)", why)
        return CollectorEngine(experiment, cfg.episodes, cfg.steps_per_batch, **kwargs)
    return fused(experiment, cfg.episodes, kernel=cfg.kernel, compile=cfg.compile, **kwargs)


class Job(ABC):
    """A kind of job (its budget, its log, its measures); :func:`run_job` drives it. ``name`` is
    its log's file stem (``episodes.csv``, ``epochs.csv``), ``asymptotic_key`` the summary's
    asymptotic measure. The learner's registry entry names the kind (``Learner.job``)."""

    name: str
    asymptotic_key: str

    @abstractmethod
    def engine(self, cfg, x, logger):
        """The engine that trains ``x``: ``run(checkpointer, resume)``, ``stats``, its log."""

    @abstractmethod
    def metadata(self, x) -> dict:
        """What the summary says about the batch (envs, runs)."""

    @abstractmethod
    def write_inputs(self, x, cfg, out) -> None:
        """The job's inputs beside its outputs (the subgoals it used)."""

    @abstractmethod
    def write_partial(self, engine, x, cfg, out) -> dict:
        """The partial log of an interrupted job and what its partial summary says."""

    @abstractmethod
    def finish(self, engine, x, cfg, out, logger) -> dict:
        """The log and the summary of a finished job."""

    @abstractmethod
    def describe(self, summary, cfg, meta) -> str:
        """The job's one-line report."""

    def close(self, x) -> None:
        """Releases the experiment's resources (env processes)."""


# -- the two kinds of job ---------------------------------------------------------------------------
class EpisodeJob(Job):
    """Four-rooms, pinball: an episode budget, episodes.csv, time to threshold in episodes."""

    name = "episodes"

    def __init__(self, cfg):
        if cfg.episodes is None:
            raise ValueError(f"env={cfg.env.name!r} has no episode budget: give episodes=N")

    def engine(self, cfg, x, logger):
        return make_engine(cfg, x, logger)

    def metadata(self, x) -> dict:
        return {"n_envs": x.env.batch_size.numel()}

    def write_inputs(self, x, cfg, out):
        if x.series is not None:
            write_series_csv(x, out / "subgoals.csv", cfg.env.name)

    def _measures(self, engine, cfg):
        log_, n, m = engine.episode_log, engine.n_envs, cfg.env.metrics
        steps = log_.matrix("steps", n, cfg.episodes)
        reached = log_.matrix("terminated", n, cfg.episodes) == 1
        return steps, reached, m

    def write_partial(self, engine, x, cfg, out) -> dict:
        from srs_torchrl.metrics import time_to_threshold

        engine.episode_log.write_csv(out / "episodes.csv.partial")
        steps, reached, m = self._measures(engine, cfg)
        ttt = time_to_threshold(steps, list(m.thresholds), m.smoothing, reached)
        return {"episodes_finished_per_run": (~torch.isnan(steps)).sum(1).tolist(),
                "time_to_threshold_reached_so_far": {f"{t:g}": int((~torch.isnan(ttt[:, j])).sum())
                                                     for j, t in enumerate(m.thresholds)}}

    def finish(self, engine, x, cfg, out, logger) -> dict:
        from srs_torchrl.metrics import summarize_episodes

        engine.episode_log.write_csv(out / "episodes.csv")
        steps, reached, m = self._measures(engine, cfg)
        summary = summarize_episodes(steps, x.series_labels, cfg.env.name, m, reached)
        summary.update(engine=type(engine).__name__, env_steps=engine.stats.env_steps, **engine.stats.extra)
        if logger is not None:
            curve = steps.mean(0)
            sem = steps.std(0) / max(steps.shape[0], 1) ** 0.5 if steps.shape[0] > 1 else torch.zeros_like(curve)
            for e in range(steps.shape[1]):
                logger.log_scalar("curves/episode_steps_mean", curve[e].item(), step=e + 1)
                logger.log_scalar("curves/episode_steps_sem", sem[e].item(), step=e + 1)
        return summary

    def describe(self, summary, cfg, meta) -> str:
        return (f"{cfg.env.name}/{cfg.shaping.name}: {meta['n_envs']} envs x {cfg.episodes} episodes, "
                f"{summary['env_steps']} steps in {summary['wall_s']:.1f} s ({summary['steps_per_second']:.0f} "
                f"steps/s, {summary['engine']}); time to threshold {threshold_text(summary)}; asymptotic "
                f"{summary['asymptotic_steps']['mean']:.2f} steps")

    asymptotic_key = "asymptotic_steps"



class EpochJob(Job):
    """Pick-and-place: an epoch budget of DDPG, epochs.csv, measures over the test success rate."""

    name = "epochs"
    asymptotic_key = "asymptotic_success_rate"

    def __init__(self, cfg):
        if cfg.episodes is not None:
            raise ValueError(f"env={cfg.env.name!r} counts epochs, not episodes: give epochs=N "
                             f"(got episodes={cfg.episodes})")
        if cfg.epochs is None or cfg.epochs < 1:
            raise ValueError(f"epochs={cfg.epochs}: expected an integer >= 1")

    def engine(self, cfg, x, logger):
        from srs_torchrl.training.offpolicy import OffPolicyTrainer

        spec = x.spec
        return OffPolicyTrainer(x, spec.epochs, spec.cycles, spec.rollouts_per_cycle, spec.batches, spec.test_rollouts,
                                logger, cfg.progress)

    def metadata(self, x) -> dict:
        return {"n_envs": x.env.batch_size.numel(), "runs": x.runs, "workers": x.workers}

    def write_inputs(self, x, cfg, out):
        if x.subgoals is not None:
            (out / "subgoals.json").write_text(json.dumps(x.subgoals, indent=1))

    def write_partial(self, engine, x, cfg, out) -> dict:
        engine.epoch_log.write_csv(out / "epochs.csv.partial")
        return {"epochs_finished": max((r["epoch"] for r in engine.epoch_log.rows), default=0)}

    def finish(self, engine, x, cfg, out, logger) -> dict:
        from srs_torchrl.metrics import summarize_success

        engine.epoch_log.write_csv(out / "epochs.csv")
        for chunk in (out / "ckpt").rglob("buffer_*.pt"):  # replay memory (GBs at paper scale): a finished job
            chunk.unlink()                                  # cannot be resumed, so it is not needed any more
        measured = "test_success_rate" if x.spec.test_rollouts > 0 else "success_rate"
        rates = engine.epoch_log.matrix(measured, x.runs, cfg.epochs)
        m = cfg.env.metrics
        summary = summarize_success(rates, x.series_labels, list(m.thresholds), m.asymptotic_window)
        st = engine.stats
        summary.update(
            measured=measured, env_steps=st.env_steps, train_env_steps_per_run=st.train_env_steps // x.runs,
            gradient_steps=st.gradient_steps, time_s={"rollouts": st.rollout_s, "learning": st.learn_s,
                                                      "tests": st.test_s,
                                                      # async: the child's collection, beside "learning"
                                                      **({"actor": st.actor_s, "actor_start": st.actor_start_s}
                                                         if x.rollouts != "sync" else {})},
            subgoals_per_episode=engine.epoch_log.matrix("subgoals", x.runs, cfg.epochs).mean(0).tolist(),
            success_rate_curve=rates.mean(0).tolist(),
        )
        if logger is not None:
            for e in range(rates.shape[1]):
                logger.log_scalar(f"curves/{measured}_mean", rates[:, e].mean().item(), step=e + 1)
        return summary

    def describe(self, summary, cfg, meta) -> str:
        return (f"{cfg.env.name}/{cfg.shaping.name}: {meta['runs']} runs x {meta['workers']} workers x {cfg.epochs} "
                f"epochs, {summary['env_steps']} env steps in {summary['wall_s']:.1f} s "
                f"({summary['steps_per_second']:.0f} steps/s); epochs to a {summary['measured']} of "
                f"{threshold_text(summary)}; asymptotic {summary['asymptotic_success_rate']['mean']:.2f} "
                f"({summary['asymptotic_window']})")

    def close(self, x):
        x.env.close()


#: The kinds of job, by ``Learner.job``.
JOBS = {"episodes": EpisodeJob, "epochs": EpochJob, "gym": GymJob}


def run_job(cfg: DictConfig) -> dict:
    """Trains one job and writes its outputs into its job directory; returns the summary."""
    check_config(cfg)
    job = JOBS[learner_for(cfg).job](cfg)
    out = job_directory(cfg)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)  # the policy's sampling (pickplace: initialisation, noise); envs have their own
    x = build_experiment(cfg)  # bad subgoals, maps, ... fail here, before any output
    checkpointer = Checkpointer(out, cfg.checkpoint_interval_s)
    try:
        # job_directory refuses a new job's directory that holds a checkpoint: one here is the job's to resume
        resume_state = checkpointer.load() if checkpointer.exists() else None
        if resume_state is not None and cfg.resume != str(out):
            log.info("resuming the job in %s from its checkpoint (resume=%s)", out, cfg.resume or "auto, submitit")
        if resume_state is None:
            (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
            job.write_inputs(x, cfg, out)
        meta = {"seed": cfg.seed, "git_commit": git_commit(), **job.metadata(x), "torch": torch.__version__}
        logger = make_logger(cfg, out)
        engine = job.engine(cfg, x, logger)
        try:
            engine.run(checkpointer, resume_state)
        except NonFiniteError as e:
            raise NonFiniteError(f"{e}. {divergence_hint(cfg)}") from None
        except Interrupted:
            partial = {"partial": True, **job.write_partial(engine, x, cfg, out), "env_steps": engine.stats.env_steps,
                       "resume": f"python -m srs_torchrl.train <the same overrides> resume={out}"}
            (out / "summary_partial.json").write_text(json.dumps(partial, indent=1))
            raise
    finally:
        job.close(x)
    summary = job.finish(engine, x, cfg, out, logger)
    (out / f"{job.name}.csv.partial").unlink(missing_ok=True)
    (out / "summary_partial.json").unlink(missing_ok=True)
    wall = engine.stats.wall_s
    summary.update(method=cfg.shaping.name, env=cfg.env.name, wall_s=wall,
                   steps_per_second=summary["env_steps"] / max(wall, 1e-9), **meta)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    if logger is not None:
        log_hparams(logger, cfg, summary, job.asymptotic_key)
    log.info("%s; outputs in %s", job.describe(summary, cfg, meta), out)
    return summary
