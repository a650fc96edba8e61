; Another author's lab bench (issue 20, item 4): reagents go into a tube, each once.
; Nothing is ever deleted, so the domain is monotone; but the PCR mix must stay free
; of ethanol, and the robot may fetch the ethanol from the cabinet and add it at any
; time: two wrong robot steps that no later step can undo. The static dead-end proof
; does not cover the PCR goal (an action adds its negative condition atom); 50
; sampled histories miss the dead end, the exhaustive search finds it.
(define (domain lab)
  (:requirements :strips :typing :negative-preconditions)
  (:types agent reagent tube - object)
  (:predicates
    (on-shelf ?r - reagent)
    (in-cabinet ?r - reagent)
    (contains ?t - tube ?r - reagent))

  (:action add
    :parameters (?r - reagent ?t - tube ?a - agent)
    :precondition (and (on-shelf ?r) (not (contains ?t ?r)))
    :effect (and (contains ?t ?r)))

  (:action fetch
    :parameters (?r - reagent ?a - agent)
    :precondition (and (in-cabinet ?r) (not (on-shelf ?r)))
    :effect (and (on-shelf ?r))))
