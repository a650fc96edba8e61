"""A masked random agent on both seats of the kitchen (PettingZoo AEC, issue 23).

    python examples/masked_random_agent.py [--domain DIR] [--seed S]

Each agent picks uniformly among the steps its ``action_mask`` allows; the episode ends
when the human's goal is complete. Prints the turns, the exact belief's top goal and the
extra steps (the negative of the summed reward).
"""

import argparse

import numpy as np

from cdp_symbolic.envs import CollabEnv

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--domain", default="domains/kitchen")
parser.add_argument("--seed", type=int, default=0)
args = parser.parse_args()

env = CollabEnv(args.domain, goal="random")
env.reset(seed=args.seed)
rng = np.random.default_rng(args.seed)
total = 0.0
for agent in env.agent_iter():
    obs, reward, terminated, truncated, info = env.last()
    if agent == "robot":
        total += reward  # the reward is shared: count it on one seat
    else:
        goal = info["goal"]  # only the human's info names its goal
    if terminated or truncated:
        env.step(None)
        continue
    action = int(rng.choice(np.flatnonzero(obs["action_mask"])))
    env.step(action)
    print(f"{agent:>5}: {env.core.actions[action]}")  # the last action is the robot's pass
best = max(info["belief"], key=info["belief"].get)
extra = env.session.metrics()["extra_steps"]
print(f"goal {goal!r}, most likely {best!r}; reward {total:+.0f}, {extra} extra steps")
