"""Structured configs: every YAML group in ``conf/`` extends one of these dataclasses.

Registered in Hydra's ConfigStore under ``<group>/<name>_schema``, so a key that does not exist
or a value of the wrong type fails when the config is composed, with Hydra's message.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING


@dataclass
class AchieverConfig:
    """When an observation achieves a subgoal: ``exact`` | ``radius`` | ``box``."""

    kind: str = "exact"
    radius: Optional[float] = None  # radius achiever; null = the radius column of the subgoal file
    half_widths: Optional[List[float]] = None  # box achiever
    indices: Optional[List[int]] = None  # observation dims compared; null = all


@dataclass
class MetricsConfig:
    """The paper's performance measures for a domain."""

    thresholds: List[float] = MISSING  # time to threshold: first episode with steps <= threshold
    smoothing: int = 1  # simple moving average window over episodes before thresholding
    asymptotic_window: int = 100  # asymptotic performance = mean steps of the last N episodes
    # ours | authors: the headline scoring of summary.json (both are in it; srs_torchrl.metrics.conventions)
    convention: str = "ours"


@dataclass
class FourRoomsEnvConfig:
    name: str = "fourrooms"
    layout: Optional[str] = None  # path to a text layout ('w' = wall); null = the paper's map
    start: int = 0
    goal: Optional[int] = None  # null = the last free cell (103 on the paper's map)
    slip: float = 0.3333333333333333  # the paper: an action fails with probability 0.33
    slip_mode: str = "sutton"  # sutton (one of the other 3 actions) | uniform_neighbour
    goal_reward: float = 1.0
    max_steps: int = 1000  # time limit per episode (a truncation)
    episodes: int = 1000  # the paper's episode budget of this domain (the root `episodes` defaults to it)
    eta: float = 0.01  # HSRS/RSRS eta of this domain (the paper's grid search)
    nrs_eta: float = 0.01  # NRS eta of this domain
    achiever: AchieverConfig = field(default_factory=AchieverConfig)
    metrics: MetricsConfig = field(default_factory=lambda: MetricsConfig(thresholds=[500, 300, 100, 50]))


@dataclass
class PinballEnvConfig:
    name: str = "pinball"
    map: str = "simple"  # a standard map (simple | hard | medium | box | empty) or a path to a .cfg file
    noise: float = 0.1  # probability that a uniformly random action is executed instead
    reward_mode: str = "paper"  # paper (-1 / -5 per step, +10000 at the target) | goal_only (authors')
    backend: str = "auto"  # physics: auto (numba on CPU, torch on CUDA) | numba | torch
    max_steps: int = 10000  # time limit per episode (a truncation)
    episodes: int = 250  # the paper's episode budget of this domain (the root `episodes` defaults to it)
    eta: float = 100.0  # HSRS/RSRS eta (the paper's grid search)
    nrs_eta: float = 100.0  # NRS eta
    achiever: AchieverConfig = field(default_factory=lambda: AchieverConfig(kind="radius", indices=[0, 1]))
    metrics: MetricsConfig = field(
        default_factory=lambda: MetricsConfig(thresholds=[3000, 2000, 1000, 500], smoothing=10, asymptotic_window=50)
    )


@dataclass
class PickPlaceEnvConfig:
    """A gymnasium-robotics Fetch task (``env=pickplace``; ``env=fetchpush``, ``env=fetchreach``):
    multi-goal (the goal observed, hindsight replay possible) or made single-goal."""

    name: str = "pickplace"
    gym_id: str = "FetchPickAndPlace-v4"  # the gymnasium-robotics task
    goal: str = "multi"  # multi: the env's own goal every episode, observed (authors' code) | single (paper's text)
    runs: int = 10  # the paper's 10 learnings per method (the root `runs` defaults to it)
    workers: int = 10  # env workers per run (the paper: ten workers)
    parallel: bool = True  # ParallelEnv (one process per env) | FetchBatchEnv (all envs in this process)
    mp_start_method: Optional[str] = None  # ParallelEnv's start method; null = torchrl's default (spawn)
    serial_env: bool = False  # parallel=false: TorchRL's SerialEnv of GymEnv copies instead (same data, slower)
    max_steps: int = 50  # episode length (a truncation; the task never terminates)
    epochs: int = 200  # the paper's epoch budget of this domain (the root `epochs` defaults to it)
    fix_goal: bool = True  # goal=single: one goal per run
    fix_object: bool = True  # goal=single: one object start per run
    eta: float = 1.0  # HSRS/RSRS eta (paper: 1)
    nrs_eta: float = 1.0  # NRS eta (paper: 1)
    srs_potential: str = "learned"  # the potential of shaping=hsrs/rsrs in this domain (paper: learned)
    subgoal_margin: Optional[float] = None  # null = the subgoal file's half-widths; a number replaces them all
    range_episodes: int = 20  # random-action episodes measuring the observation's range (random subgoals)
    metrics: MetricsConfig = field(
        default_factory=lambda: MetricsConfig(thresholds=[0.2, 0.4, 0.6, 0.8], smoothing=1, asymptotic_window=11)
    )


@dataclass
class GymMetricsConfig:
    """Measures of a Gymnasium task (``env=gym``): what each episode is scored by and the levels to reach.

    ``measure``: ``return`` (the env's undiscounted return, higher is better), ``success`` (1 for a
    successful episode, see ``success``; the smoothed value is a success rate) or ``steps`` (episode
    length, lower is better: the paper's shortest-path measure). Time to threshold = the first episode
    whose ``smoothing``-episode moving average reaches a threshold; asymptotic = the mean of the last
    ``asymptotic_window`` episodes."""

    measure: str = "return"  # return | success | steps
    thresholds: List[float] = MISSING
    smoothing: int = 10
    asymptotic_window: int = 20
    # success: terminated (ended at a terminal state: MiniGrid's goal, MountainCar's flag) | return (env return >= success_return)
    success: str = "terminated"
    success_return: Optional[float] = None
    convention: str = "ours"


@dataclass
class GymEnvConfig:
    """Any registered Gymnasium environment (``env=gym env.id=MountainCar-v0``), learned by TorchRL's losses."""

    name: str = "gym"
    id: str = MISSING  # the Gymnasium id (gymnasium.make(id, **kwargs))
    kwargs: Dict[str, Any] = field(default_factory=dict)  # passed to gymnasium.make
    imports: List[str] = field(default_factory=list)  # modules imported first (they register ids: minigrid)
    wrappers: List[str] = field(default_factory=list)  # 'module:Class' gymnasium wrappers, applied in order
    num_envs: int = 8  # parallel copies of the env per run (one vector env)
    vector: str = "sync"  # sync (one process: gymnasium SyncVectorEnv) | async (a process per copy)
    max_steps: Optional[int] = None  # time limit per episode (max_episode_steps); null = the env's own
    obs_scale: Optional[float] = None  # observations multiplied by this (MiniGrid's 0..10 codes: 0.1)
    runs: int = 5  # independent learnings (the root `runs` defaults to it; each has its own networks and copies)
    episodes: int = 200  # episodes each run learns for (the root `episodes` defaults to it)
    eta: float = 1.0  # HSRS/RSRS eta
    nrs_eta: float = 1.0  # NRS eta
    # the files shaping.subgoals=human | random name (a preset's shipped ones: paths inside the package,
    # e.g. data/doorkey/human_subgoals.yaml, or any path); empty: a new task has none
    subgoal_files: Dict[str, str] = field(default_factory=dict)
    achiever: AchieverConfig = field(default_factory=lambda: AchieverConfig(kind="box"))
    metrics: GymMetricsConfig = field(default_factory=lambda: GymMetricsConfig(thresholds=[0.0]))


@dataclass
class SARSAConfig:
    name: str = "sarsa"
    lr: float = 0.01  # paper text; the authors' code used 0.25
    gamma: float = 0.99
    temperature: float = 0.01  # not stated in the paper; the authors' code used 0.01
    target: str = "sarsa"  # sarsa (executed next action) | expected | fresh (authors')
    init: float = 0.0  # initial Q value


@dataclass
class ActorCriticConfig:
    name: str = "actor_critic"
    lr: float = 0.01  # paper text (both actor and critic); the authors' configs used 0.001
    actor_lr: Optional[float] = None  # null = lr
    critic_lr: Optional[float] = None  # null = lr
    gamma: float = 0.99
    order: int = 3  # Fourier basis order: (order + 1)^4 = 256 features on pinball's state
    variant: str = "paper"  # paper (Q(s, a) critic by SARSA, actor weighted by Q) | advantage (V critic, TD error)
    normalize_step: bool = False  # divide the step sizes by ||phi(s)||_2 (the authors' code)
    init: float = 0.0  # initial value of every actor and critic weight


@dataclass
class DDPGConfig:
    """DDPG with the defaults of OpenAI Baselines' ``her`` (``DEFAULT_PARAMS``), hindsight replay optional."""

    name: str = "ddpg"
    gamma: float = 0.98  # her: 1 - 1 / T, T = 50
    hidden: int = 256  # 'hidden'
    layers: int = 3  # 'layers'
    actor_lr: float = 0.001  # 'pi_lr'
    critic_lr: float = 0.001  # 'Q_lr'
    polyak: float = 0.95  # 'polyak' (target update once per cycle)
    action_l2: float = 1.0  # 'action_l2'
    max_u: float = 1.0  # 'max_u'
    clip_obs: float = 200.0  # 'clip_obs'
    norm_eps: float = 0.01  # 'norm_eps'
    norm_clip: float = 5.0  # 'norm_clip'
    clip_return: bool = True  # her's clip_return (and clip_pos_returns), shifted by the potential's range
    noise_eps: float = 0.2  # 'noise_eps'
    random_eps: float = 0.3  # 'random_eps'
    buffer_size: int = 1000000  # 'buffer_size' (transitions per run)
    batch_size: int = 256  # 'batch_size' (per run)
    cycles: int = 50  # 'n_cycles' per epoch
    rollouts_per_cycle: int = 2  # 'rollout_batch_size': episodes of every env worker per cycle
    batches: int = 40  # 'n_batches' per cycle
    test_rollouts: int = 10  # 'n_test_rollouts': greedy episodes of every env worker per epoch
    her: str = "none"  # 'replay_strategy': future | final | episode | none (HERReplayBuffer; needs env.goal=multi)
    replay_k: int = 4  # 'replay_k': relabelled share of a batch 1 - 1 / (1 + k) (k = 4: 0.8)
    # her: how a batch is drawn: index (episode and time indices, only the goal sources' achieved goals
    # gathered: training/her_sampler.py) | torchrl (one torchrl HERReplayBuffer per run: hindsight.py)
    her_sampler: str = "index"
    # her: the normaliser's goals: relabelled (Baselines' store_episode: a hindsight sample of the
    # episodes just stored) | stored (the episodes' own desired goals)
    norm_goals: str = "relabelled"
    # how a cycle's exploring rollouts are collected: sync (Baselines: with the policy the previous
    # cycle's gradient steps left) | async (one cycle of gradient steps behind, in a child process,
    # beside the learner's gradient steps) | lagged (async's data, in this process: a check)
    rollouts: str = "sync"


@dataclass
class DQNConfig:
    """Double DQN with TorchRL's ``DQNLoss`` (conf/agent/dqn.yaml says where the values come from)."""

    name: str = "dqn"
    gamma: float = 0.99
    lr: float = 2.5e-4
    hidden: List[int] = field(default_factory=lambda: [120, 84])
    double_dqn: bool = True
    buffer_size: int = 10000
    batch_size: int = 128
    frames_per_batch: int = 10  # env steps (all copies together) per collector batch
    utd: float = 1.0  # gradient steps per collected frame
    init_random_frames: int = 10000  # uniformly random actions first, no learning
    eps_start: float = 1.0
    eps_end: float = 0.05
    annealing_frames: int = 250000  # epsilon annealed linearly over these frames
    target_update: str = "hard"  # hard (HardUpdate every target_interval gradient steps) | soft (SoftUpdate, tau)
    target_interval: int = 50
    tau: float = 0.005
    max_grad_norm: Optional[float] = None


@dataclass
class PPOConfig:
    """PPO with TorchRL's ``ClipPPOLoss`` and ``GAE`` (conf/agent/ppo.yaml says where the values come from)."""

    name: str = "ppo"
    gamma: float = 0.99
    lr: float = 3e-4
    hidden: List[int] = field(default_factory=lambda: [64, 64])
    frames_per_batch: int = 2048  # env steps (all copies together) per collector batch
    epochs: int = 10  # passes over each batch
    mini_batch_size: int = 64
    gae_lambda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coeff: float = 0.0
    critic_coeff: float = 0.25
    loss_critic_type: str = "l2"
    normalize_advantage: bool = True
    max_grad_norm: Optional[float] = 0.5


@dataclass
class SACConfig:
    """SAC with TorchRL's ``SACLoss`` (continuous actions; conf/agent/sac.yaml says where the values come from)."""

    name: str = "sac"
    gamma: float = 0.99
    lr: float = 3e-4
    hidden: List[int] = field(default_factory=lambda: [256, 256])
    buffer_size: int = 1000000
    batch_size: int = 256
    frames_per_batch: int = 1000
    utd: float = 1.0
    init_random_frames: int = 25000
    polyak: float = 0.995  # target <- polyak target + (1 - polyak) online
    alpha_init: float = 1.0
    num_qvalue_nets: int = 2
    max_grad_norm: Optional[float] = None


@dataclass
class ShapingConfig:
    """``none`` is the base learner; ``hsrs``/``rsrs``/``nrs`` the paper's shaping methods."""

    name: str = "none"
    potential: str = "none"  # none | counter (SRS) | naive (NRS) | learned (eta * V(abstract state), learned online)
    subgoals: str = "human"  # human | random (the paper's files) | generate (fresh random) | path.csv
    eta: float = 0.0
    terminal_potential: str = "zero"  # zero (Phi(terminal) = 0) | authors (never zeroed)
    generate_series: int = 10  # subgoals=generate: how many random series
    generate_length: int = 2  # subgoals=generate: subgoals per series
    generate_seed: Optional[int] = None  # null = the job's seed
    learned_lr: float = 0.1  # potential=learned: step size of its SMDP TD update
    learned_init: float = 0.0  # potential=learned: initial value of every abstract state
    # potential=naive: paper (Phi = eta on subgoal states) | authors (eta on the step a subgoal is achieved)
    # | entry_bonus (NOT potential based: eta on every entry into a subgoal state; collector engine)
    variant: str = "paper"


@dataclass
class LoggerConfig:
    name: str = "tensorboard"  # tensorboard | none
    log_interval: int = 50  # collector iterations between TensorBoard points


@dataclass
class TrainConfig:
    env: Any = MISSING
    agent: Any = MISSING
    shaping: ShapingConfig = MISSING
    logger: LoggerConfig = MISSING
    runs: int = 100  # independent runs per subgoal series (the base learner: runs in total)
    # The budget: episode-budget domains (fourrooms, pinball) count `episodes`, epoch-budget ones
    # (pickplace) count `epochs`; config.yaml defaults each to the env's own, null where it has none.
    episodes: Optional[int] = None  # episodes each run learns for (config.yaml: ${env.episodes})
    epochs: Optional[int] = None  # epochs each run learns for (config.yaml: ${env.epochs})
    seed: int = 0
    device: str = "cpu"
    threads: int = 1  # torch intra-op threads; small batched ops run fastest on one
    steps_per_batch: int = 1  # env steps per collector batch per env; 1 = exact online SARSA
    engine: str = "auto"  # auto | fused (one step for all runs: four-rooms, pinball) | collector (any TorchRL env)
    # engine=fused, its step kernel: auto (numba on CPU where the engine has a numba kernel, else
    # torch) | numba (compiled per-run loop; four-rooms: bit for bit as torch for target sarsa,
    # pinball: the same outcome in distribution) | torch (the eager torch ops: byte-identical to
    # engine=collector on CPU)
    kernel: str = "auto"
    compile: bool = False  # engine=fused kernel=torch: run its step through torch.compile
    progress: bool = True  # show a progress bar
    checkpoint_interval_s: float = 120.0  # seconds between checkpoints (<job>/ckpt/last.pt)
    resume: Optional[str] = None  # a job directory to continue (same config); outputs go there
    # The reproduction a preset declares (paper | authors | null): the report shows the paper's
    # numbers beside such jobs even at another eta than the paper's text, marked as such.
    reproduces: Optional[str] = None
    output_dir: str = "${hydra:runtime.output_dir}"


def register_configs() -> None:
    cs = ConfigStore.instance()
    cs.store(name="train_schema", node=TrainConfig)
    cs.store(group="env", name="fourrooms_schema", node=FourRoomsEnvConfig)
    cs.store(group="env", name="pinball_schema", node=PinballEnvConfig)
    cs.store(group="env", name="pickplace_schema", node=PickPlaceEnvConfig)
    cs.store(group="env", name="gym_schema", node=GymEnvConfig)
    cs.store(group="agent", name="sarsa_schema", node=SARSAConfig)
    cs.store(group="agent", name="actor_critic_schema", node=ActorCriticConfig)
    cs.store(group="agent", name="ddpg_schema", node=DDPGConfig)
    cs.store(group="agent", name="dqn_schema", node=DQNConfig)
    cs.store(group="agent", name="ppo_schema", node=PPOConfig)
    cs.store(group="agent", name="sac_schema", node=SACConfig)
    cs.store(group="shaping", name="shaping_schema", node=ShapingConfig)
    cs.store(group="logger", name="logger_schema", node=LoggerConfig)
