; Collaborative kitchen of Ghose, Gitelson et al., Sec. 4.2 ("Task and Problem
; Representation"): a human and a robot take turns to cook one of the 30 meals of
; Table 1 (htn_specs/kitchen/*.yaml).
;
; The nine action schemas are the paper's A = {gather(i,a), pour(i,d,a), mix(i,a),
; cook(i,a), turn_on(i,a), collect_water(t,a), blend(i,a), reduce_heat(i,a),
; serve(i,a)}. Each has exactly one parameter of type agent, always the LAST one, so
; a step is the ground action without its agent, e.g. (pour yogurt blender).
;
; Design rules (checked by cdp-compile: the dead-end proof and the pddlgym check line;
; tests/test_replay_crosscheck.py replays episodes on unified-planning and pddlgym):
;  * Monotone: the only deleted atom is (in-storage ?i), which only (gather ?i)
;    itself needs. Every negative precondition is the step's own "done" atom, which
;    only that step adds. Hence a step, once applicable, stays applicable until it is
;    done, and a wrong step costs extra steps but never makes a recipe unreachable.
;  * Gates: preconditions only ask for what every recipe using the step does before
;    it (an ingredient is gathered before it is poured, the blender is on before it
;    blends, the pan holds the food and the stove is on before it cooks, ...).
;  * STRIPS + typing + negative preconditions; no conditional/quantified effects,
;    no equality, no either-types, so that pddlgym 0.0.7 and unified-planning both
;    load it. No schema has two non-agent parameters of overlapping types, so no
;    ground action repeats an argument (pddlgym would drop those).
(define (domain kitchen)
  (:requirements :strips :typing :negative-preconditions)
  (:types
    agent item - object
    ingredient utensil equipment - item
    cup spoon - utensil
    container appliance - equipment)

  ; The pan sits on the stove; mixing is done with the serving spoon; water comes
  ; from the sink (collect_water), not from the shelf.
  (:constants
    water - ingredient
    pan - container
    stove - appliance
    serving_spoon - spoon)

  (:predicates
    ; the item is on the storage shelf (ingredients, utensils, bowl, glass)
    (in-storage ?i - item)
    ; the item is in the workspace, ready to use (gathered, or fixed in place)
    (at-workspace ?i - item)
    ; static: the equipment has a power switch (stove, blender)
    (switchable ?e - equipment)
    ; power state of the stove and the blender
    (on ?e - equipment)
    ; the stove was turned down to a simmer
    (heat-reduced ?e - appliance)
    ; the measuring cup holds water from the sink
    (has-water ?t - cup)
    ; ingredient ?i is in container ?d
    (in ?i - ingredient ?d - container)
    ; ingredient ?i was cooked in the pan
    (cooked ?i - ingredient)
    (mixed ?c - container)
    (blended ?c - container)
    ; the container holds a finished dish (set by cook, mix, blend)
    (ready-to-serve ?c - container)
    ; the container's content was served (pan: into the bowl, blender: into the glass)
    (served ?c - container))

  ; Take an item from the storage shelf to the workspace. General: it commits to
  ; nothing but "some recipe that uses ?i".
  (:action gather
    :parameters (?i - item ?a - agent)
    :precondition (and (in-storage ?i))
    :effect (and (at-workspace ?i) (not (in-storage ?i))))

  ; Put ingredient ?i into container ?d (pan, blender, bowl, glass). Specific: the
  ; container tells which food type is being made.
  (:action pour
    :parameters (?i - ingredient ?d - container ?a - agent)
    :precondition (and (at-workspace ?i) (at-workspace ?d) (not (in ?i ?d)))
    :effect (and (in ?i ?d)))

  ; Stir the content of container ?i with the serving spoon.
  (:action mix
    :parameters (?i - container ?a - agent)
    :precondition (and (at-workspace ?i) (at-workspace serving_spoon) (not (mixed ?i)))
    :effect (and (mixed ?i) (ready-to-serve ?i)))

  ; Cook ingredient ?i in the pan on the (running) stove.
  (:action cook
    :parameters (?i - ingredient ?a - agent)
    :precondition (and (in ?i pan) (on stove) (not (cooked ?i)))
    :effect (and (cooked ?i) (ready-to-serve pan)))

  ; Switch on the stove or the blender.
  (:action turn_on
    :parameters (?i - equipment ?a - agent)
    :precondition (and (switchable ?i) (not (on ?i)))
    :effect (and (on ?i)))

  ; Fill the measuring cup with water at the sink; the water is then in the
  ; workspace and can be poured into the pan or the blender.
  (:action collect_water
    :parameters (?t - cup ?a - agent)
    :precondition (and (at-workspace ?t) (not (has-water ?t)))
    :effect (and (has-water ?t) (at-workspace water)))

  ; Run the (switched-on) blender.
  (:action blend
    :parameters (?i - container ?a - agent)
    :precondition (and (on ?i) (not (blended ?i)))
    :effect (and (blended ?i) (ready-to-serve ?i)))

  ; Turn the running stove down to a simmer.
  (:action reduce_heat
    :parameters (?i - appliance ?a - agent)
    :precondition (and (on ?i) (not (heat-reduced ?i)))
    :effect (and (heat-reduced ?i)))

  ; Serve the finished dish of ?i: the pan's food into the bowl, the blender's
  ; smoothie poured into the glass.
  (:action serve
    :parameters (?i - container ?a - agent)
    :precondition (and (ready-to-serve ?i) (not (served ?i)))
    :effect (and (served ?i)))
)
