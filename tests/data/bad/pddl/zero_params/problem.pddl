(define (problem mini-smoothie)
  (:domain mini-kitchen)
  (:objects
    human robot - agent
    yogurt strawberry - ingredient
    bowl - container)
  (:init
    (hand-free human) (hand-free robot)
    (on-counter yogurt) (on-counter strawberry)
    (on-counter bowl) (on-counter blender))
  (:goal (and (in yogurt blender) (in strawberry blender) (blended blender))))
