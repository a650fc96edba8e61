; The kitchen of Sec. 4.2: a blender, a sink with water, a pan on a stove, a
; serving bowl, a glass, a serving spoon, an eating spoon, a measuring cup, and a
; storage shelf with every ingredient of Table 1. The pan, the stove, the serving
; spoon and water are constants of the domain.
;
; The :goal below is only a placeholder (Plain Oatmeal) for tools that want one:
; the collaborative scenario draws the human's goal from htn_specs/kitchen/*.yaml,
; each of which carries its own PDDL goal condition.
(define (problem kitchen-meal)
  (:domain kitchen)
  (:objects
    human robot - agent
    oats salt yogurt sugar tomato oil pasta cucumber lettuce onion kale - ingredient
    strawberries blueberries chocolate_chips nuts cheese carrot broccoli - ingredient
    avocado bananas apple - ingredient
    measuring_cup - cup
    eating_spoon - spoon
    blender bowl glass - container)
  (:init
    ; fixed equipment is in the workspace from the start
    (at-workspace pan) (at-workspace stove) (at-workspace blender)
    (switchable stove) (switchable blender)
    ; the storage shelf
    (in-storage oats) (in-storage salt) (in-storage yogurt) (in-storage sugar)
    (in-storage tomato) (in-storage oil) (in-storage pasta) (in-storage cucumber)
    (in-storage lettuce) (in-storage onion) (in-storage kale)
    (in-storage strawberries) (in-storage blueberries) (in-storage chocolate_chips)
    (in-storage nuts) (in-storage cheese) (in-storage carrot) (in-storage broccoli)
    (in-storage avocado) (in-storage bananas) (in-storage apple)
    (in-storage measuring_cup) (in-storage serving_spoon) (in-storage eating_spoon)
    (in-storage bowl) (in-storage glass))
  (:goal (and (in water pan) (in oats pan) (in salt pan) (cooked oats) (served pan)
              (at-workspace bowl) (at-workspace eating_spoon)))
)
