; Hide-and-seek on a grid (paper Sec. 5). Two agents, hider and seeker, move between
; free cells; cells, adjacency and furniture come from a generated problem
; (tools/make_grid_pddl.py <map>/map.txt).
;
; - (adjacent ?from ?to): 8-connected, both directions listed; a diagonal exists only
;   when both orthogonal cells are free (no corner cutting); walls and furniture cells
;   are not cells at all. (diagonal ?from ?to) marks the diagonal ones (path cost
;   sqrt 2 in the simulator's shortest paths).
; - Agents may share a cell: that is the capture, checked by the simulator.
; - Heading is not a fluent: an agent faces the direction of its last move and `stay`
;   keeps it. Field of view and line of sight live in
;   cdp_symbolic.scenarios.hide_seek.visibility, not in PDDL.
; - (next-to ?o ?c): free cell ?c is 8-adjacent to furniture ?o; (tall ?o): ?o blocks
;   sight (low furniture only blocks movement).
(define (domain hide-and-seek)
  (:requirements :strips :typing :negative-preconditions)
  (:types
    agent - object
    cell - object
    furniture - object)
  (:predicates
    (at ?a - agent ?c - cell)
    (adjacent ?from - cell ?to - cell)
    (diagonal ?from - cell ?to - cell)
    (next-to ?o - furniture ?c - cell)
    (tall ?o - furniture))

  (:action move
    :parameters (?from - cell ?to - cell ?a - agent)
    :precondition (and (at ?a ?from) (adjacent ?from ?to) (not (at ?a ?to)))
    :effect (and (at ?a ?to) (not (at ?a ?from))))

  (:action stay
    :parameters (?c - cell ?a - agent)
    :precondition (at ?a ?c)
    :effect (at ?a ?c)))
