# The smallest sweep: two cells on the furniture domain, one trial per goal. The second
# cell breaks the robot's ties with draws from the episode's seeded generator, so the
# same bytes on every backend also show that no randomness comes from the backend.
#   cdp sweep studies/smoke.yaml --out build/smoke [--backend ray] [--workers 2]
description: Smoke test of `cdp sweep`, ours (cdp) with both tie rules on furniture.
seed: 0
trials: 1
domains:
  - ../domains/furniture
grid:
  method: cdp
  ties: [order, random]
