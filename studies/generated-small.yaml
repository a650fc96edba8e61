# A small family of generated domains (issue 22, item 5): every parameter varies, and
# the structures the 54-domain probe left untested are in: human-only steps, an
# either-agent step that enables a human-only one, a seal that closes a step of
# another goal.
#
#   cdp generate studies/generated-small.yaml --out build/generated-small
#   python tools/generated_headroom.py studies/generated-small.yaml
#
# docs/generate.md describes every parameter.
name: small
description: six small generated domains covering every parameter
seed: 1
count: 6
mode: draw
params:
  goals: [2, 3]
  prefix: {min: 0, max: 3}
  clique: [1, 2]
  choices: [0, 1]
  specific: [1, 2]
  human_only: [0, 1]
  enabling: [0, 1]
  blocking: [0, 1]
  epsilon: [0, 0.1]          # human noise, recorded for cdp eval --epsilon
