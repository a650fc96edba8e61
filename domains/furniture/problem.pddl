; A flat-pack box holding the parts of a chair, a stool and a table, and a tool box
; with a screwdriver and an allen key. The :goal is a placeholder (the chair); the
; human's goal is drawn from htn_specs/furniture/*.yaml.
(define (problem furniture-assembly)
  (:domain furniture)
  (:objects
    human robot - agent
    seat tabletop - board
    front_legs back_legs - legs
    backrest footrest - panel
    screwdriver allen_key - tool)
  (:init
    (in-storage seat) (in-storage tabletop)
    (in-storage front_legs) (in-storage back_legs)
    (in-storage backrest) (in-storage footrest)
    (in-storage screwdriver) (in-storage allen_key))
  (:goal (and (attached front_legs seat) (attached back_legs seat)
              (attached backrest seat) (fastened seat) (upright seat)))
)
