# Oatmeal (Table 1): basic water, oats, salt; additional strawberries, blueberries,
# chocolate chips. Sec. 4.2: "filling a pan with water, adding oats and salt to the
# pan, and cooking. Variations include adding toppings like strawberries,
# blueberries, or chocolate chips."
#
# Interpretation:
# - Water is fetched with the measuring cup: (gather measuring_cup) then
#   (collect_water measuring_cup); both are general (oatmeal, smoothie, stew, pasta
#   salad), only (pour water pan) commits to a pan dish.
# - Water goes in first, then oats and salt in any order; the stove may be switched
#   on at any time before cooking.
# - The oatmeal is served from the pan into the bowl and eaten with the eating
#   spoon; toppings go on top, into the bowl, after serving (so the toppings'
#   gathers may happen at any time, but their pours come last).
# - "Fruit" = strawberries + blueberries (the fruit of this row of Table 1).
goals:
  - name: Plain Oatmeal
    condition: >-
      (and (in water pan) (in oats pan) (in salt pan) (cooked oats) (served pan)
           (at-workspace bowl) (at-workspace eating_spoon))
    htn:
      id: root
      chain:
        - id: main
          clique:
            - id: cooking
              chain:
                - id: prep
                  clique:
                    - chain: ["(gather measuring_cup)", "(collect_water measuring_cup)"]
                    - "(gather oats)"
                    - "(gather salt)"
                    - "(turn_on stove)"
                - "(pour water pan)"
                - clique: ["(pour oats pan)", "(pour salt pan)"]
                - "(cook oats)"
            - "(gather bowl)"
            - "(gather eating_spoon)"
        - "(serve pan)"

  - name: Fruit Oatmeal
    extends: Plain Oatmeal
    insert:
      - into: main
        nodes: ["(gather strawberries)", "(gather blueberries)"]
      - into: root
        at: end
        nodes:
          - id: toppings
            clique: ["(pour strawberries bowl)", "(pour blueberries bowl)"]
    add_condition: "(and (in strawberries bowl) (in blueberries bowl))"

  - name: Chocolate Oatmeal
    extends: Plain Oatmeal
    insert:
      - into: main
        nodes: ["(gather chocolate_chips)"]
      - into: root
        at: end
        nodes:
          - id: toppings
            clique: ["(pour chocolate_chips bowl)"]
    add_condition: "(and (in chocolate_chips bowl))"

  - name: Fruit Chocolate Oatmeal
    extends: Fruit Oatmeal
    insert:
      - into: main
        nodes: ["(gather chocolate_chips)"]
      - into: toppings
        nodes: ["(pour chocolate_chips bowl)"]
    add_condition: "(and (in chocolate_chips bowl))"
