# Root config of `python -m srs_torchrl.train`. Every number is overridable on the command
# line (`runs=10 episodes=200 shaping.eta=0.1 env.max_steps=500`), every group by name.
defaults:
  - train_schema          # the TrainConfig dataclass: unknown keys and wrong types fail here
  - shaping: hsrs         # none | hsrs | rsrs | nrs (a domain without subgoals, fetchreach, overrides it to none)
  - env: fourrooms        # the domain and its paper settings: fourrooms | pinball | pickplace (| fetchreach)
  - agent: ${env}         # the domain's learner (fourrooms -> sarsa, pinball -> actor_critic, pickplace -> ddpg)
  - logger: tensorboard   # tensorboard | none
  - _self_                # before the experiment: a preset may override this file's keys (reproduces)
  - experiment: null      # presets that change several groups: paper_text_fourrooms, paper_fourrooms, ...

# Independent runs per subgoal series (four-rooms: 10 human series x 100 = 1000 envs); a domain
# may set its own (pickplace: env.runs = 10, the paper's 10 learnings).
runs: ${oc.select:env.runs,100}
# The budget is the domain's own: episodes (fourrooms 1000, pinball 250) or epochs (pickplace 200);
# the one a domain does not count is null (episodes=200 or epochs=20 override).
episodes: ${oc.select:env.episodes,null}  # episodes each run learns for (episode-budget domains)
epochs: ${oc.select:env.epochs,null}      # epochs each run learns for (pickplace: Baselines' epochs of cycles)
seed: 0
device: cpu
threads: 1         # torch threads: the batched tabular ops are tiny, and extra threads only contend
steps_per_batch: 1 # env steps per collector batch; 1 = exact online SARSA
engine: auto       # auto: fused where it can run the job (four-rooms SARSA, pinball actor-critic), else collector
kernel: auto       # engine=fused: auto (numba on CPU) | numba | torch (eager torch ops: byte-identical to engine=collector)
compile: false     # engine=fused kernel=torch: torch.compile its step (same outcome in distribution, not bit for bit)
progress: true
checkpoint_interval_s: 120  # a checkpoint every 2 minutes, at the end and on Ctrl-C
resume: null       # resume=<job dir>: continue a stopped job (give the same overrides)
# The reproduction the job declares (paper | authors | null): the report shows the paper's numbers
# beside such jobs, marked where our eta differs from the paper's text. The domains' defaults are the
# authors' code values (env/*.yaml, agent/*.yaml), which reproduce the paper's table; a preset with
# the text's values (experiment=paper_text_fourrooms) sets `paper`.
reproduces: authors

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${hydra:runtime.choices.env}_${hydra:runtime.choices.shaping}_seed${seed}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra:job.num}_${hydra:runtime.choices.env}_${hydra:runtime.choices.shaping}_seed${seed}
  job:
    chdir: false
