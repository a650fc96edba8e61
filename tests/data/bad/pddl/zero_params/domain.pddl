; Defect: tidy has no parameters at all, so no agent.
(define (domain mini-kitchen)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types
    agent item - object
    ingredient container - item)
  (:constants blender - container)
  (:predicates
    (on-counter ?i - item)
    (holding ?a - agent ?i - item)
    (hand-free ?a - agent)
    (in ?i - ingredient ?c - container)
    (blended ?c - container))

  (:action pick
    :parameters (?i - item ?a - agent)
    :precondition (and (on-counter ?i) (hand-free ?a))
    :effect (and (holding ?a ?i) (not (hand-free ?a)) (not (on-counter ?i))))

  (:action pour
    :parameters (?i - ingredient ?c - container ?a - agent)
    :precondition (and (holding ?a ?i) (on-counter ?c) (not (in ?i ?c)))
    :effect (and (in ?i ?c) (hand-free ?a) (not (holding ?a ?i))))

  (:action tidy
    :parameters ()
    :precondition (and (on-counter blender))
    :effect (and (not (on-counter blender))))

  (:action blend
    :parameters (?c - container ?a - agent)
    :precondition (and (= ?c blender) (hand-free ?a) (not (blended ?c)))
    :effect (blended ?c)))
