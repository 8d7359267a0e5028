"""Training engines: each steps envs and learns; :mod:`srs_torchrl.training.runner` owns the job.

- :class:`CollectorEngine`: TorchRL's ``Collector`` over any TorchRL env, the learner's
  ``LossModule`` and optimizer (``engine=collector``).
- :class:`FusedSARSAEngine` (four-rooms) and :class:`FusedActorCriticEngine` (pinball): the same
  pure functions for all runs in one step, without the per-call overhead (``engine=fused``).
"""
from srs_torchrl.training.engines.base import OnPolicyEngine, EpisodeStats
from srs_torchrl.training.engines.collector import CollectorEngine, collector_carrier
from srs_torchrl.training.engines.fused_actor_critic import FusedActorCriticEngine
from srs_torchrl.training.engines.fused_sarsa import FusedSARSAEngine

__all__ = ["CollectorEngine", "FUSED_ENGINES", "FusedActorCriticEngine", "FusedSARSAEngine", "OnPolicyEngine",
           "EpisodeStats", "collector_carrier", "fused_engine_for"]

#: The fused engines, each with its ``unsupported(experiment) -> str | None``.
FUSED_ENGINES = (FusedSARSAEngine, FusedActorCriticEngine)


def fused_engine_for(experiment):
    """``(engine class, None)`` of the fused engine that runs ``experiment``, or ``(None, why not)``."""
    reasons = []
    for engine in FUSED_ENGINES:
        why = engine.unsupported(experiment)
        if why is None:
            return engine, None
        reasons.append(why)
    return None, "; ".join(reasons)
