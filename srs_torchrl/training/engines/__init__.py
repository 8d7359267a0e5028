"""Training engines: each steps envs and learns; :mod:`srs_torchrl.training.runner` owns the job.

- :class:`CollectorEngine`: TorchRL's ``Collector`` over any TorchRL env, the learner's
  ``LossModule`` and optimizer (``engine=collector``).
- :class:`FusedEngine`: the base of the domains' fused engines (``engine=fused``): the same pure
  functions for all runs in one step, without the per-call overhead. Each domain's lives in its
  folder (``training/domains/fourrooms/engine.py``, ``training/domains/pinball/engine.py``) and
  is named by the learner's registry entry (:mod:`srs_torchrl.training.domains`).
"""
from srs_torchrl.training.engines.base import EpisodeStats, OnPolicyEngine
from srs_torchrl.training.engines.collector import CollectorEngine, collector_carrier
from srs_torchrl.training.engines.fused import FusedEngine

__all__ = ["CollectorEngine", "EpisodeStats", "FusedEngine", "OnPolicyEngine", "collector_carrier"]
