"""Learners over UVFA inputs, of two kinds (`algos.kinds`): off-policy ones with
`update(batch) -> metrics` (ddpg, td3, sac, dqn, gcsl) and on-policy PPO with
`learn(episodes, reward, rng)`; each has a Config dataclass, `policy()` (its Actor) and the
capabilities its registry entry declares (`hindsight.config.learners.LEARNERS`, which also
names its config section and its builder). None of them sees HER or replay. Each learner
is imported from its own module (`hindsight.algos.ddpg.DDPG`), the builders from
`hindsight.algos.factory`: importing this package runs nothing else."""
