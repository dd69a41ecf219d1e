"""Off-policy learners over UVFA inputs. Each: a Config dataclass and a learner with
`act(observation, goal, explore, rng)` and `update(batch) -> metrics`. None of them sees HER."""

from hindsight.algos.common import Learner
from hindsight.algos.ddpg import DDPG

__all__ = ["DDPG", "Learner"]
