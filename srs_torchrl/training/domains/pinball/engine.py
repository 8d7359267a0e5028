"""The fused pinball engine: the Fourier actor-critic with subgoal shaping for all runs in one step.

Two step kernels (``kernel=``): ``torch`` composes the pure functions that the TorchRL modules
call (the physics of ``PinballEnv`` through its backend, ``executed_action`` and
``pinball_reward``, the shaping of ``SubgoalShaping``, ``gumbel_max`` of the softmax actor, the
``FourierBasis``, and :func:`linear_actor_critic_gradients`, the closed-form gradients that
``ActorCriticLoss`` hands to autograd) on plain tensors, and applies the SGD step; it draws the
same random numbers in the same order as the Collector engine, so on CPU both write the same
episodes. ``numba`` (the CPU default, ``kernel=auto``) runs blocks of steps of one run at a time
in one compiled kernel composed of the same rules written per element
(:mod:`srs_torchrl.training.domains.pinball.kernel`): the same outcome in distribution.
"""
from __future__ import annotations

import numpy as np
import torch

from srs_torchrl.agents.actor_critic_loss import ActorCriticLoss
from srs_torchrl.agents.fourier import fourier_features
from srs_torchrl.agents.linear_actor_critic import LinearACRates, linear_actor_critic_gradients, linear_values
from srs_torchrl.agents.qtable import gumbel_max
from srs_torchrl.envs.pinball import PinballEnv, executed_action, pinball_reward
from srs_torchrl.training.domains.pinball.spec import PinballSpec
from srs_torchrl.training.engines.base import check_finite, first_nonfinite
from srs_torchrl.shaping.transform import SubgoalShaping
from srs_torchrl.training.engines.fused import FusedEngine, common_unsupported, env_transform, resolve_kernel
from srs_torchrl.training.engines.kernel_out import OUT_SIZE

__all__ = ["FusedActorCriticEngine", "ac_fused_unsupported"]


def ac_fused_unsupported(experiment) -> str | None:
    """Why the fused actor-critic engine cannot run this experiment (None if it can)."""
    base = experiment.env.base_env
    if not isinstance(base, PinballEnv) or not isinstance(getattr(experiment, "spec", None), PinballSpec):
        return f"the fused actor-critic engine runs PinballEnv, not {type(base).__name__}"
    spec = experiment.spec
    if (base.noise, base.reward_mode) != (spec.noise, spec.reward_mode):  # a hand-built experiment
        return f"an env whose noise, reward mode {(base.noise, base.reward_mode)} are not its spec's"
    if base.starts.shape[0] != 1:
        return "a pinball map with several start points (their draws at resets follow the whole batch)"
    loss = experiment.loss
    if not isinstance(loss, ActorCriticLoss) or loss.linear_parts() is None:
        return "a learner other than the linear actor-critic"
    if len(experiment.optimizer.param_groups) != 2:
        return "an optimizer without the actor's and the critic's parameter groups"
    shaping = env_transform(experiment.env, SubgoalShaping)
    if shaping is not None and not shaping.potential.potential_based:
        return "a bonus that is not potential based (its numba kernel applies gamma * Phi' - Phi)"
    return common_unsupported(experiment)


class FusedActorCriticEngine(FusedEngine):
    """Online one-step actor-critic with HSRS/RSRS/NRS shaping on ``PinballEnv``.

    As :class:`FusedSARSAEngine`: runs that have their budget leave the batch, the random
    numbers are drawn for the whole batch and indexed. The Fourier features of a state are the
    same numbers whatever the batch (``FourierBasis``), so they match the Collector engine's.

    Args:
        experiment: from :func:`build_experiment` (pinball, actor-critic; see :func:`ac_fused_unsupported`).
        episodes: the episode budget of every run.
        logger, log_interval, progress: see :class:`OnPolicyEngine`.
        kernel: ``torch`` (the torch ops; the physics is compiled, numba on CPU: byte-identical
            to the Collector engine), ``numba`` (one compiled kernel per block of steps of each run:
            the same outcome in distribution, several times faster) or ``auto`` (numba where
            :func:`numba_kernel_unsupported` allows it, else torch).
        compile: accepted for the config's sake.

    Examples:
        >>> # python -m srs_torchrl.train env=pinball engine=fused   (the default for env=pinball)
    """

    unsupported = staticmethod(ac_fused_unsupported)  # asked by runner.make_engine
    STATE = FusedEngine.STATE + ("s", "a", "features")

    def __init__(self, experiment, episodes: int, logger=None, log_interval: int = 50, progress: bool = False,
                 kernel: str = "auto", compile: bool = False):
        super().__init__(experiment, episodes, logger, log_interval, progress)
        spec = self.spec
        self.basis, actor_head, critic_head = experiment.loss.linear_parts()
        self.theta, self.w = actor_head.weight, critic_head.weight  # the weights (the state), not numbers
        self.actor_lr, self.critic_lr = spec.actor_lr, spec.critic_lr
        self.start_state = torch.zeros(4, dtype=torch.float64)
        self.start_state[:2] = self.base.starts[0]
        from srs_torchrl.training.domains.pinball.kernel import numba_kernel_unsupported

        self.kernel_name = resolve_kernel(kernel, compile, numba_kernel_unsupported(self), compiles=False)
        if self.kernel_name == "numba":
            self._numba_setup()

    def _start(self, fresh: bool) -> None:
        if self.kernel_name == "numba":
            return self._start_numba(fresh)
        n = self.n_envs
        self.s = self.start_state.expand(n, 4).clone()
        self.features = self.basis(self.s)
        self.a = None
        if fresh:  # the Collector's first policy call: [n, 5] uniforms for a_0 at the reset state
            u = torch.rand(n, self.base.n_actions)
            self.a = gumbel_max(linear_values(self.features, self.theta.detach()), u)

    def _start_observation(self) -> torch.Tensor:
        return self.start_state.expand(self.n_envs, 4)

    def extra_state_dict(self) -> dict:
        return {"env_rng": self.base.rng.get_state()}

    def _restore(self, state: dict) -> None:
        super()._restore(state)
        self.base.rng.set_state(state["env_rng"])

    def _iterate(self) -> bool:
        if self.kernel_name == "numba":
            return self._iterate_numba()
        idx, n, base = self.idx, self.n_envs, self.base
        u_noise, random_action = base.noise_draws()
        # The policy's two draws of the Collector engine: a_{t+1} at the next state, then a fresh a'.
        u_next = torch.rand(n, base.n_actions)[idx]
        u_fresh = torch.rand(n, base.n_actions)[idx]
        if u_noise is not None:
            u_noise, random_action = u_noise[idx], random_action[idx]
        executed = executed_action(self.a, self.spec.noise, u_noise, random_action)
        s2, reached = base.physics(self.s, executed)
        reward = pinball_reward(executed, reached, self.spec.reward_mode)
        terminated = reached
        steps = self.steps + 1
        truncated = torch.zeros_like(terminated) if self.max_steps is None else steps >= self.max_steps
        done = terminated | truncated
        truncated = done & ~terminated
        node, count, phi_next, shaped = self.shape(s2, reward, terminated, self.node, self.count, self.phi,
                                                   self.centres, self.valid, self.successors)
        ep_ret, ep_env_ret = self.ep_ret + shaped, self.ep_env_ret + reward
        any_done = bool(done.any())
        theta, w = self.theta.detach(), self.w.detach()
        if theta.shape[0] != idx.shape[0]:
            theta, w = theta[idx], w[idx]
        # Features of s' (the transition's), and of the stream's next state (a reset one where done).
        features_next = self.basis(s2)
        s_next, features_stream = s2, features_next
        if any_done:
            s_next = torch.where(done.unsqueeze(-1), self.start_state, s2)
            features_stream = self.basis(s_next)
        logits_next = linear_values(features_next, theta)
        a_next = gumbel_max(logits_next if not any_done else linear_values(features_stream, theta), u_next)
        fresh = gumbel_max(logits_next, u_fresh)  # a' drawn afresh at s' (used after a truncation)
        a_prime = torch.where(truncated, fresh, a_next)
        g = linear_actor_critic_gradients(
            self.features.unsqueeze(1), features_next.unsqueeze(1), theta, w, self.a.unsqueeze(1),
            a_prime.unsqueeze(1), shaped.unsqueeze(1), terminated.unsqueeze(1), self.spec.gamma,
            self.spec.variant, self.spec.normalize_step)
        td = g["td_error"].squeeze(1)
        logits = g["logits"].squeeze(1)
        if not bool((torch.isfinite(shaped) & torch.isfinite(td) & torch.isfinite(logits).all(-1)).all()):
            # Weights made non-finite by the last step's update show here first: that update is
            # the failure, named at its step as the Collector engine names it.
            for weights in (theta, w):
                first_nonfinite([("learner parameter after the update", weights.reshape(weights.shape[0], 1, -1))],
                                idx, self.stats.iterations)
            check_finite([("reward", shaped), ("td_error", td), ("actor logits", logits)], idx, self.stats.iterations + 1)
        # The SGD step on ActorCriticLoss: p - lr * grad (in place while every run is in the batch).
        if theta.shape[0] == self.n_envs:
            self.theta.data.add_(g["grad_actor"], alpha=-self.actor_lr)
            self.w.data.add_(g["grad_critic"], alpha=-self.critic_lr)
        else:
            self.theta.data[idx] = theta.add(g["grad_actor"], alpha=-self.actor_lr)
            self.w.data[idx] = w.add(g["grad_critic"], alpha=-self.critic_lr)
        self.s, self.a, self.features = s_next, a_next, features_stream
        return self.after_step(td, any_done, done, terminated, (steps, ep_ret, ep_env_ret, node, count, phi_next))

    # -- kernel=numba ---------------------------------------------------------------------------
    def _numba_setup(self) -> None:
        """The constant arrays of the numba kernel: physics, shaping tables, basis, learner."""
        from srs_torchrl.envs.pinball import ACTION_EFFECTS
        from srs_torchrl.envs.pinball_numba import PinballKernel
        from srs_torchrl.training.domains.pinball import kernel as nk

        base, sh, basis = self.base, self.shaping, self.basis
        phys = base.kernel if base.kernel is not None else PinballKernel(base.map, ACTION_EFFECTS)
        self._phys = nk.PinballPhysics(phys.effects, phys.bbox, phys.edges, phys.n_edges, phys.r, phys.target[0],
                                       phys.target[1], phys.target_radius, self.spec.reward_mode == "paper",
                                       self.spec.noise, 0 if self.max_steps is None else int(self.max_steps))
        node0 = count0 = phi0 = None  # the reset state's history: set by _start_numba
        if sh is not None:
            centres = sh.centres.detach().cpu().contiguous()
            k = centres.shape[1]
            radius = sh.achiever.radius.detach().cpu().to(centres.dtype)
            rows = radius.shape[0] if radius.ndim == 2 else 1
            radius2 = torch.broadcast_to(radius ** 2, (rows, k)).contiguous()
            idx = sh.achiever.indices if sh.achiever.indices is not None else list(range(base.state.shape[-1]))
            partial = sh.requires is not None
            requires = sh.requires.cpu().contiguous() if partial else torch.zeros(1, 1, dtype=torch.int64)
            self._shaping = nk.RadiusShaping(
                True, centres.numpy(), radius2.numpy(), sh.valid.cpu().contiguous().numpy(),
                sh.successors.cpu().contiguous().numpy(), requires.numpy(), partial, np.asarray(idx, dtype=np.int64),
                self.spec.shaping.kind, self.spec.shaping.eta, self.spec.shaping.gamma,
                self.spec.shaping.terminal_potential == "zero", node0, count0, phi0)
        else:
            z = np.zeros((1, 1))
            self._shaping = nk.RadiusShaping(
                False, z.astype(np.float32)[:, :, None], z.astype(np.float32), z.astype(np.bool_),
                np.zeros((1, 1, 1), np.bool_), z.astype(np.int64), False, np.zeros(1, np.int64), 0, 0.0, 0.0, True,
                node0, count0, phi0)
        self._basis_args = (basis.low.double().cpu().numpy().copy(), basis.scale.double().cpu().numpy().copy(),
                            int(basis.order))
        spec = self.spec
        self._rates = LinearACRates(spec.gamma, spec.actor_lr, spec.critic_lr, spec.variant == "paper",
                                    spec.normalize_step)

    def _numba_features(self, state: np.ndarray) -> np.ndarray:
        f, o1 = self.basis.num_features, self.basis.order + 1
        out = np.empty(f)
        fourier_features(np.ascontiguousarray(state, dtype=np.float64), *self._basis_args, out,
                         *(np.empty(f) for _ in range(4)), np.empty(o1), np.empty(o1))
        return out

    def _start_numba(self, fresh: bool) -> None:
        from srs_torchrl.training.domains.pinball import kernel as nk

        n = self.n_envs
        self.s = self.start_state.expand(n, 4).clone()
        self.start_features = self._numba_features(self.start_state.numpy())
        self._basis = nk.FourierStart(*self._basis_args, self.start_state.numpy(), self.start_features)
        self._shaping = self._shaping._replace(**dict(zip(("node0", "count0", "phi0"),
                                                          (t.numpy() for t in self._initial_rows()))))
        self.features = torch.from_numpy(np.tile(self.start_features, (n, 1)))  # float64 [n, F]
        self.a = torch.zeros(n, dtype=torch.long)
        if fresh:  # a_0 at the reset state, one uniform per run
            u = torch.rand(n, dtype=torch.float64)
            nk.start_actions(self.idx.numpy(), self.theta.detach().numpy(), self.features.numpy(), u.numpy(),
                             self.a.numpy(), np.empty(self.base.n_actions))

    def numba_loop(self):
        """The loop state as the kernel's :class:`~.kernel.ACLoop` (numpy views)."""
        from srs_torchrl.training.domains.pinball.kernel import ACLoop

        return ACLoop(self.idx.numpy(), self.theta.detach().numpy(), self.w.detach().numpy(), self.s.numpy(),
                      self.a.numpy(), self.features.numpy())

    def numba_draws(self, k: int):
        """A block's random numbers, drawn with torch (the checkpointed RNG states): the action
        noise from the env's generator, the two policy draws of each step from the global one."""
        from srs_torchrl.training.domains.pinball.kernel import ACDraws

        base, m = self.base, self.idx.shape[0]
        if self.spec.noise > 0.0:
            u_noise = torch.rand((m, k), generator=base.rng, dtype=torch.float64).numpy()
            random_action = torch.randint(0, base.n_actions, (m, k), generator=base.rng).numpy()
        else:
            u_noise, random_action = np.zeros((m, 0)), np.zeros((m, 0), dtype=np.int64)
        return ACDraws(u_noise, random_action, torch.rand((m, k, 2), dtype=torch.float64).numpy())

    def _iterate_numba(self) -> bool:
        from srs_torchrl.training.domains.pinball.kernel import ERROR_NAMES, ac_block, block_steps

        k = block_steps(self.idx.shape[0])
        out = np.zeros(OUT_SIZE)
        ac_block(k, self.episodes, self.numba_loop(), self.numba_counters(), self.numba_draws(k), self._phys,
                 self._shaping, self._basis, self._rates, self.episode_log.arrays(), out)
        return self._after_block(out, ERROR_NAMES)

    def _initial_rows(self):
        """Per env (all ``n``): node, count and Phi of the reset state's history."""
        if self.shaping is not None:
            return self.node0.contiguous(), self.count0.contiguous(), self.phi0.contiguous()
        z = torch.zeros(self.n_envs, dtype=torch.long)
        return z, z, torch.zeros(self.n_envs, dtype=torch.float32)
