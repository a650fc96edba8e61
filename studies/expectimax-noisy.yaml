# Issue 16 under human noise (epsilon = 0.1), furniture only (see studies/expectimax.yaml).
#   cdp sweep studies/expectimax-noisy.yaml --out build/expectimax-noisy --workers 2
description: expect-entropy and expect-cdp against ours and the baselines, epsilon = 0.1.
seed: 0
trials: 3
domains:
  - ../domains/furniture
grid:
  - method: [cdp, expect-entropy, expect-cdp, igm-original, bd-original, recursive-bayes]
    epsilon: 0.1
