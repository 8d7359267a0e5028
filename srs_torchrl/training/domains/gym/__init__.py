"""Any registered Gymnasium environment as a domain (``env=gym env.id=...``), learned by TorchRL's
own losses (``agent=dqn | ppo | sac``): spec, env, subgoals, learners, the trainer and its job."""
