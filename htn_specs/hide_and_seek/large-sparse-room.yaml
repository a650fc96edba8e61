# Hider strategies ("policy bank", paper Sec. 5.2.3) for map large-sparse-room
# (domains/hide_and_seek/large-sparse-room/map.txt), read by
# cdp_symbolic.scenarios.hide_seek.strategies.load_strategy_spec.
#
# strategies: list of
#   name:      unique strategy name
#   waypoints: chain of references the route passes through, in order (may be [])
#   hide_at:   the hiding place (a reference); the hider stays once it is there
#   note:      optional free text
# A reference is a free cell (c<row>_<col>, the names of problem.pddl), a spot of
# map.txt, or an object (= its 8-adjacent free cell with the lowest visibility score).
# Compiled route: all tied shortest paths through the waypoints; a hider off the route
# joins it at the nearest route cell; tied moves are equally likely.
# evasion: the fixed evasive manoeuvre, the same under every strategy: once the hider
#   sees the seeker it makes `steps` moves, each to a neighbour (or stay) out of the
#   seeker's view if there is one, else farthest from it; then it resumes its route.
# cdp: divergence, a key of cdp_symbolic.inference.divergence.DIVERGENCES: here
#   `disjoint`, the paper's count divergence for tied moves (the number of strategy
#   pairs sharing no prescribed move at a cell; `count` would also count pairs whose
#   tie sets merely differ). theta: this map's CDP threshold (Eq. 9). Rule: the
#   smallest integer theta >= 4 that leaves at most a fifth of the free cells above it (the paper's
#   theta = 4 was set for its own maps). Here: M ranges 0..24 over 28 pairs; theta = 4
#   would mark 183 of the 191 cells, theta = 19 marks 33.
evasion:
  steps: 2
cdp:
  divergence: disjoint
  theta: 19
strategies:
  - name: behind-sofa
    waypoints: [c04_04]
    hide_at: c02_02
  - name: behind-west-plant
    waypoints: [c07_02]
    hide_at: c05_00
  - name: partition-nook
    waypoints: [c04_09]
    hide_at: partition-nook
  - name: south-west-nook
    waypoints: [c11_03]
    hide_at: south-west-nook
  - name: behind-fridge
    waypoints: [c12_11]
    hide_at: behind-fridge
  - name: behind-cabinet
    waypoints: [c10_06]
    hide_at: c12_08
  - name: behind-east-plant
    waypoints: [c08_11]
    hide_at: c11_12
  - name: behind-pillar
    waypoints: [c05_06]
    hide_at: behind-pillar
