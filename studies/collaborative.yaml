# The collaborative study that docs/collaborative-study.md reports (issue 15, item 7):
# the subset of studies/collaborative-full.yaml (about 23 CPU-hours) that fits in about
# half an hour on a 2-core laptop. Regenerate the page with
#
#   cdp sweep studies/collaborative.yaml --out build/collaborative --workers 2
#   python tools/study_report.py build/collaborative --out docs/collaborative-study.md
#
# Block 1: every method, old and original, at the paper's defaults, exact and
#          epsilon-noisy humans (0.05, 0.1), robot width top-5 by the belief mixture.
# Block 2: ours under every reading of Eq. 11 x every G(F) scale x both tie rules,
#          exact and epsilon = 0.1.
# Block 3: the n-gram robot width (the paper's get_actions) for every method, exact and
#          epsilon = 0.1.
# Block 4: full robot width for ours, the original baselines and the floor, exact
#          humans only (full width costs ~30x the top-5 tree; cdp-general and
#          igm-best-leaf at full width alone would take about 4 CPU-hours).
# Not in the grid: the learned belief (a trained predictor is not an EvalOptions field),
# lambda1/lambda2 and the human expansion model (each method keeps its own).
description: >-
  Ours (cdp) against every baseline, old and original, on kitchen and furniture: the
  paper's defaults under exact and noisy humans; every reading of Eq. 11, every scale
  of G(F) and both tie rules for ours; the n-gram and full robot widths.
seed: 0
trials: 3
domains:
  - ../domains/kitchen
  - ../domains/furniture
grid:
  - method: all
    epsilon: [0, 0.05, 0.1]
  - method: cdp
    informativeness: [similarity, change]
    g_scale: [probability, per-step, goals]
    ties: [order, random]
    epsilon: [0, 0.1]
  - method: all
    width: ngram
    epsilon: [0, 0.1]
  - method: [cdp, igm-original, recursive-bayes, bd-original, passive]
    width: full
