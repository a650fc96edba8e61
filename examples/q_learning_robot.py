"""Tabular Q-learning in the robot's seat on furniture (Gymnasium, issue 23).

    python examples/q_learning_robot.py [--episodes 3000] [--eval 150] [--seed 0]

(about 3 minutes on a shared core; the learning curve it prints is in docs/envs.md)

The human is the toolkit's simulated human with a random goal (Chair, Stool or Table)
that the robot never sees. Reward: -1 per extra step (a step outside the human's goal),
``--turn-cost`` per turn, so helping pays and guessing wrong costs. Early on, every goal
shares the human's steps: a robot step then is a guess. A good robot waits (passes)
until the human's revealing step, then helps with the goal's own steps.

Every ``--every`` training episodes, the greedy policy is scored on the same ``--eval``
held-out episodes (seeds 10**6 + k) as a masked random seat and an always-pass seat:
mean return, extra steps and turns; and of the robot's moves while the exact belief
still allows two or more goals (``ambiguous_moves`` per episode), the share that are
guesses (a step not in every live goal) and the share that are passes.
"""

import argparse
from collections import Counter, defaultdict

import numpy as np

from cdp_symbolic.envs import RobotSeatEnv

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--domain", default="domains/furniture")
parser.add_argument("--episodes", type=int, default=3000)
parser.add_argument("--every", type=int, default=500)
parser.add_argument("--eval", type=int, default=150)
parser.add_argument("--turn-cost", type=float, default=0.1)
parser.add_argument("--alpha", type=float, default=0.02, help="the step size's floor")
parser.add_argument("--gamma", type=float, default=1.0)
parser.add_argument("--seed", type=int, default=0)
args = parser.parse_args()

env = RobotSeatEnv(args.domain, turn_reward=-args.turn_cost)
PASS = env.action_space.n - 1
Q: defaultdict = defaultdict(lambda: np.zeros(env.action_space.n))
N: defaultdict = defaultdict(lambda: np.zeros(env.action_space.n))  # visits: step 1/n
rng = np.random.default_rng(args.seed)


def key(obs):
    return obs["observation"].tobytes()


def greedy(obs):
    legal = np.flatnonzero(obs["action_mask"])
    q = Q[key(obs)][legal]
    return int(legal[np.flatnonzero(q == q.max())[0]])


def in_goal(action, goal):
    bit = env.core.bank.vocab.index.get(env.core.actions[action])
    return bit is not None and (env.core.bank.goals[goal].mask >> bit) & 1


def episode(policy, seed, learn=False, explore=0.0):
    """One episode; with ``learn``, Q-learning updates. Returns the return, the extra
    steps, the turns, and the robot's moves while the belief allows 2+ goals: how many,
    how many were guesses (a step not in every live goal), how many passes."""
    obs, info = env.reset(seed=seed)
    ret, ambiguous, guesses, waits = 0.0, 0, 0, 0
    done = False
    while not done:
        legal = np.flatnonzero(obs["action_mask"])
        a = int(rng.choice(legal)) if rng.random() < explore else policy(obs)
        live = [i for i, p in enumerate(info["belief"].values()) if p > 0]
        if len(live) > 1:
            ambiguous += 1
            waits += a == PASS
            guesses += a != PASS and not all(in_goal(a, g) for g in live)
        nobs, r, done, trunc, info = env.step(a)
        done = done or trunc
        if learn:
            nxt = 0.0 if done else Q[key(nobs)][np.flatnonzero(nobs["action_mask"])].max()
            k = key(obs)
            N[k][a] += 1
            Q[k][a] += max(1.0 / N[k][a], args.alpha) * (r + args.gamma * nxt - Q[k][a])
        obs, ret = nobs, ret + r
    m = env.session.metrics()
    return ret, m["extra_steps"], len(env.session.done), ambiguous, guesses, waits


def score(policy):
    rows = np.array([episode(policy, 10**6 + k) for k in range(args.eval)])
    mean, tot = rows.mean(axis=0), rows.sum(axis=0)
    return {
        "return": round(float(mean[0]), 3),
        "extra": round(float(mean[1]), 3),
        "turns": round(float(mean[2]), 3),
        "ambiguous_moves": round(float(mean[3]), 3),
        "guess_share": round(float(tot[4] / max(tot[3], 1)), 3),
        "pass_share": round(float(tot[5] / max(tot[3], 1)), 3),
    }


def rand(obs):
    return int(rng.choice(np.flatnonzero(obs["action_mask"])))


print("random seat     ", score(rand))
print("always pass     ", score(lambda obs: PASS))
print("Q, 0 episodes   ", score(greedy))
for ep in range(1, args.episodes + 1):
    episode(greedy, ep, learn=True, explore=max(0.05, 1.0 - ep / (0.5 * args.episodes)))
    if ep % args.every == 0:
        print(f"Q, {ep:>4} episodes", score(greedy), f"{len(Q)} states")


def unneeded(counter):
    """Count the robot's steps the goal did not need (it is complete without them)."""
    s = env.session
    g, done, vocab = env.core.bank.goals[s.play.goal], s.play.ctx.tracker.done, env.core.bank.vocab
    for agent, step in s.done:
        if agent == "robot" and step is not None:
            bit = vocab.index.get(step)
            if bit is None or g.is_complete(done & ~(1 << bit)):
                counter[step] += 1


wasted: Counter = Counter()
for k in range(args.eval):
    episode(greedy, 10**6 + k)
    unneeded(wasted)
print("the trained robot's unneeded steps on the held-out episodes:", dict(wasted.most_common(6)))
