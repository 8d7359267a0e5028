"""What to try when a job stops on a NaN or infinite value: a hint from the job's own config."""
from __future__ import annotations

from omegaconf import DictConfig

__all__ = ["divergence_hint"]


def divergence_hint(cfg: DictConfig) -> str:
    """One sentence of what to change, for the learner and settings of ``cfg``.

    Examples:
        >>> from omegaconf import OmegaConf
        >>> cfg = OmegaConf.create({"agent": {"name": "actor_critic", "lr": 0.01, "normalize_step": False},
        ...                         "shaping": {"name": "hsrs", "eta": 100.0}})
        >>> for part in divergence_hint(cfg).split("; or "):
        ...     print(part)
        the learner diverged: try agent.normalize_step=true (the step size divided by ||phi(s)||, as the authors' code and the pinball default do)
        a smaller step size (agent.lr=0.01; e.g. agent.lr=0.001)
        a smaller shaping.eta (now 100)
    """
    ag, sh = cfg.agent, cfg.shaping
    tries = []
    if ag.name == "actor_critic" and not ag.get("normalize_step", False):
        tries.append("agent.normalize_step=true (the step size divided by ||phi(s)||, as the authors' code and the "
                     "pinball default do)")
    lrs = [k for k in ("lr", "actor_lr", "critic_lr") if ag.get(k) is not None]
    if lrs:
        tries.append("a smaller step size (" + ", ".join(f"agent.{k}={ag[k]:g}" for k in lrs) + f"; e.g. agent.lr="
                     f"{float(ag[lrs[0]]) / 10:g})")
    if sh.name != "none" and float(sh.get("eta", 0.0)) > 0:
        tries.append(f"a smaller shaping.eta (now {float(sh.eta):g})")
    if ag.name == "actor_critic" and cfg.get("env") is not None and cfg.env.get("reward_mode") == "paper":
        tries.append("env.reward_mode=goal_only (the authors' rewards: +10000 only)")
    return "the learner diverged: try " + "; or ".join(tries) if tries else "the learner diverged"
