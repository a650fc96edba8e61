; A stool's parts, two tools and a paint pot. The :goal is a placeholder.
(define (problem painted-stool)
  (:domain painted-furniture)
  (:objects
    human robot - agent
    seat - board
    front_legs back_legs - legs
    footrest - panel
    screwdriver allen_key - tool
    paint - paint)
  (:init
    (in-storage seat) (in-storage front_legs) (in-storage back_legs)
    (in-storage footrest) (in-storage screwdriver) (in-storage allen_key)
    (in-storage paint))
  (:goal (and (fastened seat) (upright seat) (painted seat paint)))
)
