# Hider strategies ("policy bank", paper Sec. 5.2.3) for map small-dense-room
# (domains/hide_and_seek/small-dense-room/map.txt), read by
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
#   theta = 4 was set for its own maps). Here: M ranges 4..17 over 21 pairs; theta = 4
#   would mark 44 of the 45 cells, theta = 12 marks 9 (the room's middle).
evasion:
  steps: 2
cdp:
  divergence: disjoint
  theta: 12
strategies:
  - name: behind-bookshelf
    waypoints: [c02_05]
    hide_at: c00_07
  - name: east-nook
    waypoints: []
    hide_at: east-nook
  - name: behind-piano
    waypoints: [c04_07]
    hide_at: c06_07
  - name: behind-cabinet
    waypoints: [c07_03]
    hide_at: c07_07
  - name: west-nook
    waypoints: []
    hide_at: west-nook
  - name: behind-table
    waypoints: []
    hide_at: c05_00
  - name: behind-sofa
    waypoints: []
    hide_at: c02_02
