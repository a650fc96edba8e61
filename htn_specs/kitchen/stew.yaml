# Stew (Table 1): basic water, salt, onion, tomato, lettuce, cucumber, carrot,
# broccoli; additional avocado, cheese. Sec. 4.2: "filling a pan with water and
# adding salt, onion, tomato, and various vegetables to the pan. Variations include
# adding avocado, cheese, or both. The stew is cooked on the stove, mixed, and then
# served."
#
# Interpretation:
# - Water first (measuring cup from the sink into the pan); meanwhile the other
#   ingredients, the serving spoon and the stove may be gathered / switched on in
#   any order. Then all ingredients go into the pan in any order.
# - "Cooked on the stove" is (cook water): the broth, with everything in it, is
#   brought to the boil; then it simmers (reduce_heat stove), is mixed with the
#   serving spoon and served from the pan into the bowl.
# - Avocado is cooked with the other vegetables; cheese is stirred in at the end,
#   just before mixing.
# - "Veggie Stew" is the basic recipe (lettuce, cucumber, carrot, broccoli are the
#   "various vegetables"), so the base is abstract and Veggie Stew adds nothing.
goals:
  - name: Stew
    abstract: true
    condition: >-
      (and (in water pan) (in salt pan) (in onion pan) (in tomato pan)
           (in lettuce pan) (in cucumber pan) (in carrot pan) (in broccoli pan)
           (cooked water) (heat-reduced stove) (mixed pan) (served pan)
           (at-workspace bowl))
    htn:
      id: root
      chain:
        - id: main
          clique:
            - id: cooking
              chain:
                - id: prep
                  clique:
                    - chain:
                        - "(gather measuring_cup)"
                        - "(collect_water measuring_cup)"
                        - "(pour water pan)"
                    - "(gather salt)"
                    - "(gather onion)"
                    - "(gather tomato)"
                    - "(gather lettuce)"
                    - "(gather cucumber)"
                    - "(gather carrot)"
                    - "(gather broccoli)"
                    - "(turn_on stove)"
                    - "(gather serving_spoon)"
                - id: add
                  clique:
                    - "(pour salt pan)"
                    - "(pour onion pan)"
                    - "(pour tomato pan)"
                    - "(pour lettuce pan)"
                    - "(pour cucumber pan)"
                    - "(pour carrot pan)"
                    - "(pour broccoli pan)"
                - "(cook water)"
                - "(reduce_heat stove)"
                - id: finish
                  chain: ["(mix pan)"]
            - "(gather bowl)"
        - "(serve pan)"

  - name: Veggie Stew
    extends: Stew

  - name: Avocado Stew
    extends: Stew
    insert:
      - into: prep
        nodes: ["(gather avocado)"]
      - into: add
        nodes: ["(pour avocado pan)"]
    add_condition: "(and (in avocado pan))"

  - name: Cheese Stew
    extends: Stew
    insert:
      - into: prep
        nodes: ["(gather cheese)"]
      - into: finish
        at: start
        nodes: ["(pour cheese pan)"]
    add_condition: "(and (in cheese pan))"

  - name: Avocado Cheese Stew
    extends: Avocado Stew
    insert:
      - into: prep
        nodes: ["(gather cheese)"]
      - into: finish
        at: start
        nodes: ["(pour cheese pan)"]
    add_condition: "(and (in cheese pan))"
