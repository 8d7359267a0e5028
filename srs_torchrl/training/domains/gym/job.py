"""The kind of job of ``env=gym``: an episode budget per run, ``episodes.csv`` (the same columns as
the paper's domains), and a summary under ``env.metrics`` (return, success or steps)."""
from __future__ import annotations

import yaml

from srs_torchrl.training.domains.gym.trainer import GymTrainer

__all__ = ["GymJob"]


class GymJob:
    """The runner's job for Gymnasium learnings (the interface of ``runner.Job``).

    Examples:
        >>> GymJob.name, GymJob.asymptotic_key
        ('episodes', 'asymptotic')
    """

    name = "episodes"
    asymptotic_key = "asymptotic"  # the summary names it asymptotic_<measure>; see finish()

    def __init__(self, cfg):
        if cfg.episodes is None or int(cfg.episodes) < 1:
            raise ValueError(f"episodes={cfg.episodes}: expected an integer >= 1")
        self.asymptotic_key = f"asymptotic_{cfg.env.metrics.measure}"

    def engine(self, cfg, x, logger):
        return GymTrainer(x, logger, cfg.logger.log_interval, cfg.progress)

    def metadata(self, x) -> dict:
        return {"n_envs": x.spec.num_envs, "runs": x.spec.learnings}

    def write_inputs(self, x, cfg, out) -> None:
        if x.series is None:
            return
        a, sf = x.achiever, x.subgoals
        rows, names = {}, {}
        for n in range(x.series.num_series):
            label = int(x.series.labels[n])
            rows.setdefault(label, [x.series.centres[n, k].tolist() for k in range(int(x.series.lengths[n]))])
            if sf is not None and sf.names and sf.names[n]:
                names.setdefault(label, list(sf.names[n]))
        data = {"source": None if sf is None else str(sf.source),
                "achiever": {"kind": type(a).__name__, "indices": a.indices,
                             **{k: getattr(a, k).tolist() for k in ("radius", "half_widths") if hasattr(a, k)}},
                "series": [rows[k] for k in sorted(rows)]}
        if names:
            data["names"] = [names.get(k, []) for k in sorted(rows)]
        if sf is not None and sf.predicates:  # a predicate file: flag i (a subgoal's centre) is predicate i
            data["predicates"] = [{"flag": i, "predicate": p.spec, "args": dict(p.args)}
                                  for i, p in enumerate(sf.predicates)]
        (out / "subgoals.yaml").write_text(yaml.safe_dump(data, sort_keys=False))

    def _scores(self, engine, cfg):
        from srs_torchrl.metrics.levels import episode_scores

        log_, n, e, m = engine.episode_log, engine.n_envs, cfg.episodes, cfg.env.metrics
        cols = {k: log_.matrix(k, n, e) for k in ("steps", "terminated", "env_return")}
        return episode_scores(m.measure, cols["steps"], cols["terminated"], cols["env_return"], m.success,
                              m.success_return)

    def write_partial(self, engine, x, cfg, out) -> dict:
        engine.episode_log.write_csv(out / "episodes.csv.partial")
        return {"runs_finished": engine.current, "episodes_finished_per_run": engine.episode_log.filled.tolist()}

    def finish(self, engine, x, cfg, out, logger) -> dict:
        from srs_torchrl.metrics.levels import summarize_levels

        engine.episode_log.write_csv(out / "episodes.csv")
        m = cfg.env.metrics
        summary = summarize_levels(self._scores(engine, cfg), x.series_labels, m.measure, list(m.thresholds),
                                   m.smoothing, m.asymptotic_window)
        summary.update(engine=type(engine).__name__, env_steps=engine.stats.env_steps,
                       env_steps_per_run=list(engine.run_steps), agent=cfg.agent.name, gym_id=cfg.env.id)
        if logger is not None:
            for ep, v in enumerate(summary["curve"]):
                logger.log_scalar(f"curves/episode_{m.measure}_mean", v, step=ep + 1)
        return summary

    def describe(self, summary, cfg, meta) -> str:
        from srs_torchrl.training.jobdir import threshold_text

        asym = summary[self.asymptotic_key]["mean"]
        return (f"gym {cfg.env.id}/{cfg.agent.name}/{cfg.shaping.name}: {meta['runs']} runs x {meta['n_envs']} envs x "
                f"{cfg.episodes} episodes, {summary['env_steps']} env steps in {summary['wall_s']:.1f} s "
                f"({summary['steps_per_second']:.0f} steps/s); episodes to a smoothed {cfg.env.metrics.measure} of "
                f"{threshold_text(summary)}; asymptotic {cfg.env.metrics.measure} {asym:.3f}")

    def close(self, x) -> None:
        pass


