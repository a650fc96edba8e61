# Pasta (Table 1): basic tomato, oil, pasta; additional cheese, carrot, onion,
# broccoli. Sec. 4.2: "The pasta sauce is prepared by blending tomatoes, pouring
# them into a pan with oil, and cooking it on the stove. The pasta is added to the
# stove and cooked. Variations include adding cheese or vegetables to the pasta."
#
# Interpretation:
# - Sauce: (pour tomato blender), (turn_on blender), (blend blender), and, once the
#   oil is in the pan, the blended tomato goes into the pan: (pour tomato pan).
#   Cooking the sauce is (cook tomato); it then simmers: (reduce_heat stove).
# - The pasta (and, in the Veggie variants, carrot, onion, broccoli) is added to
#   the simmering sauce in any order and cooked: (cook pasta).
# - Cheese is stirred in after the pasta is cooked, before mixing.
# - The dish is mixed with the serving spoon and served from the pan into the bowl.
# - "Veggie" = carrot + onion + broccoli (all three additional vegetables).
# - Table 1 has no plain pasta, so the base is abstract.
goals:
  - name: Pasta
    abstract: true
    condition: >-
      (and (in tomato blender) (blended blender) (in oil pan) (in tomato pan)
           (cooked tomato) (heat-reduced stove) (in pasta pan) (cooked pasta)
           (mixed pan) (served pan) (at-workspace bowl))
    htn:
      id: root
      chain:
        - id: main
          clique:
            - id: cooking
              chain:
                - id: prep
                  clique:
                    - id: sauce
                      chain:
                        - "(gather tomato)"
                        - "(pour tomato blender)"
                        - "(turn_on blender)"
                        - "(blend blender)"
                    - chain: ["(gather oil)", "(pour oil pan)"]
                    - "(turn_on stove)"
                    - "(gather pasta)"
                    - "(gather serving_spoon)"
                - "(pour tomato pan)"
                - "(cook tomato)"
                - "(reduce_heat stove)"
                - id: add
                  clique: ["(pour pasta pan)"]
                - "(cook pasta)"
                - id: finish
                  chain: ["(mix pan)"]
            - "(gather bowl)"
        - "(serve pan)"

  - name: Tomato Cheese Pasta
    extends: Pasta
    insert:
      - into: prep
        nodes: ["(gather cheese)"]
      - into: finish
        at: start
        nodes: ["(pour cheese pan)"]
    add_condition: "(and (in cheese pan))"

  - name: Veggie Pasta
    extends: Pasta
    insert:
      - into: prep
        nodes: ["(gather carrot)", "(gather onion)", "(gather broccoli)"]
      - into: add
        nodes: ["(pour carrot pan)", "(pour onion pan)", "(pour broccoli pan)"]
    add_condition: "(and (in carrot pan) (in onion pan) (in broccoli pan))"

  - name: Veggie Cheese Pasta
    extends: Veggie Pasta
    insert:
      - into: prep
        nodes: ["(gather cheese)"]
      - into: finish
        at: start
        nodes: ["(pour cheese pan)"]
    add_condition: "(and (in cheese pan))"
