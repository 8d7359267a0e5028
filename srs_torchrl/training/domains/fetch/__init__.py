"""The Fetch tasks (pick-and-place, push, reach): the whole off-policy experiment of a config
(``build``), trained by :class:`srs_torchrl.training.offpolicy.OffPolicyTrainer`."""
