; The furniture domain (domains/furniture) with a paint pot: the smallest domain on
; which htn_specs/README.md's `wrap` example, Painted Stool, compiles and checks
; (tests/test_htn_loader.py). Same design rules as the furniture: monotone, STRIPS +
; typing + negative preconditions, no schema with overlapping parameter types.
(define (domain painted-furniture)
  (:requirements :strips :typing :negative-preconditions)
  (:types
    agent item - object
    part board tool paint - item
    legs panel - part)

  (:predicates
    (in-storage ?i - item)
    (at-bench ?i - item)
    (attached ?p - part ?b - board)
    (tightened ?b - board ?t - tool)
    (fastened ?b - board)
    (upright ?b - board)
    (painted ?b - board ?x - paint))

  (:action fetch
    :parameters (?i - item ?a - agent)
    :precondition (and (in-storage ?i))
    :effect (and (at-bench ?i) (not (in-storage ?i))))

  (:action attach
    :parameters (?p - part ?b - board ?a - agent)
    :precondition (and (at-bench ?p) (at-bench ?b) (not (attached ?p ?b)))
    :effect (and (attached ?p ?b)))

  (:action tighten
    :parameters (?b - board ?t - tool ?a - agent)
    :precondition (and (at-bench ?b) (at-bench ?t) (not (tightened ?b ?t)))
    :effect (and (tightened ?b ?t) (fastened ?b)))

  (:action flip
    :parameters (?b - board ?a - agent)
    :precondition (and (fastened ?b) (not (upright ?b)))
    :effect (and (upright ?b)))

  ; Paint the upright piece (the seat is painted once it stands on its legs).
  (:action apply
    :parameters (?x - paint ?b - board ?a - agent)
    :precondition (and (at-bench ?x) (upright ?b) (not (painted ?b ?x)))
    :effect (and (painted ?b ?x)))
)
