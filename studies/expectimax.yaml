# Issue 16: the expectimax planner against ours and the original baselines.
#   cdp sweep studies/expectimax.yaml --out build/expectimax --workers 2
#   python tools/study_report.py build/expectimax --out docs/expectimax-study.md --study studies/expectimax.yaml
# Exact humans on both domains, epsilon = 0.1 on furniture only: under noise the 99 %
# coverage expands nearly every reply and a kitchen decision takes 3-6 s (a kitchen
# epsilon = 0.1 cell would take about an hour on 2 cores). Learned beliefs are not a
# sweep factor.
description: >-
  expect-entropy and expect-cdp against cdp, igm-original, bd-original and
  recursive-bayes, paired per episode.
seed: 0
trials: 3
domains:
  - ../domains/kitchen
  - ../domains/furniture
grid:
  - method: [cdp, expect-entropy, expect-cdp, igm-original, bd-original, recursive-bayes]
