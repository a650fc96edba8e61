; Furniture assembly: the paper's motivating example (Sec. 1: "the steps for
; assembling a chair are similar to those for a stool"). A human and a robot take
; turns to build a chair, a stool or a table from flat-pack parts
; (htn_specs/furniture/*.yaml).
;
; Every schema has exactly one parameter of type agent, the last one; a step is the
; ground action without it, e.g. (attach front_legs seat).
;
; Same design rules as the kitchen, checked the same way (cdp-compile's dead-end
; proof and pddlgym check line, tests/test_replay_crosscheck.py): monotone (only (in-storage ?i) is deleted, and only (fetch ?i) needs
; it; every negative precondition is the step's own "done" atom), STRIPS + typing +
; negative preconditions, and no schema whose non-agent parameters have
; overlapping types. A part attached to the wrong board is not glued there: a wrong
; step costs a step, it does not use the part up.
(define (domain furniture)
  (:requirements :strips :typing :negative-preconditions)
  (:types
    agent item - object
    part board tool - item
    legs panel - part)

  (:predicates
    ; the item is in the flat-pack box / tool box
    (in-storage ?i - item)
    ; the item is on the workbench
    (at-bench ?i - item)
    ; part ?p is attached (hand-tight) to board ?b
    (attached ?p - part ?b - board)
    ; board ?b's joints were tightened with tool ?t
    (tightened ?b - board ?t - tool)
    ; board ?b's joints are tight (with whichever tool)
    (fastened ?b - board)
    ; the assembled piece stands on its legs
    (upright ?b - board))

  ; Take a part or a tool to the workbench.
  (:action fetch
    :parameters (?i - item ?a - agent)
    :precondition (and (in-storage ?i))
    :effect (and (at-bench ?i) (not (in-storage ?i))))

  ; Attach a part (a leg frame, the backrest, the footrest) to a board (the seat
  ; or the tabletop), hand-tight.
  (:action attach
    :parameters (?p - part ?b - board ?a - agent)
    :precondition (and (at-bench ?p) (at-bench ?b) (not (attached ?p ?b)))
    :effect (and (attached ?p ?b)))

  ; Tighten all joints of a board with a tool (screwdriver or allen key).
  (:action tighten
    :parameters (?b - board ?t - tool ?a - agent)
    :precondition (and (at-bench ?b) (at-bench ?t) (not (tightened ?b ?t)))
    :effect (and (tightened ?b ?t) (fastened ?b)))

  ; Turn the assembled piece over so it stands on its legs.
  (:action flip
    :parameters (?b - board ?a - agent)
    :precondition (and (fastened ?b) (not (upright ?b)))
    :effect (and (upright ?b)))
)
