# Hider strategies ("policy bank", paper Sec. 5.2.3) for map crossroad
# (domains/hide_and_seek/crossroad/map.txt), read by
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
#   would mark 103 of the 128 cells, theta = 16 marks 13: the crossroad and the
#   hallway mouths.
evasion:
  steps: 2
cdp:
  divergence: disjoint
  theta: 16
strategies:
  - name: behind-bookshelf
    waypoints: [c03_07]
    hide_at: c01_03
  - name: behind-statue
    waypoints: [c03_07]
    hide_at: c00_11
  - name: north-east-alcove
    waypoints: [c07_11]
    hide_at: north-east-alcove
  - name: south-east-alcove
    waypoints: [c07_11]
    hide_at: south-east-alcove
  - name: behind-sofa
    waypoints: [c11_07]
    hide_at: c14_04
  - name: south-corner
    waypoints: [c11_07]
    hide_at: south-corner
  - name: behind-crates
    waypoints: [c07_03]
    hide_at: c04_00
  - name: behind-low-crates
    waypoints: [c07_03]
    hide_at: c10_00
