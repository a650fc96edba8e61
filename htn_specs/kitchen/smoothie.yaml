# Smoothie (Table 1): basic water, yogurt, sugar; additional strawberries,
# blueberries, bananas, apple, chocolate chips, kale, tomato. Sec. 4.2: "adding
# water, yogurt, and sugar to the blender, followed by specific fruits or chocolate,
# depending on the recipe. The smoothie is blended, and the final product is poured
# into a glass."
#
# Interpretation:
# - Gather the measuring cup (then collect water), yogurt, sugar, the variant's
#   extras and the glass in any order. Water, yogurt, sugar go into the blender in
#   any order, followed by the extras in any order, then (turn_on blender),
#   (blend blender).
# - "Poured into a glass" is (serve blender): pour(i, d) puts an ingredient into a
#   container, and the blender is itself a pour target, so pouring the blender's
#   content is the serve step of the blender (the glass must be gathered before).
# - Variant extras: Berry = strawberries + blueberries; Fruit = bananas + apple;
#   Chocolate = chocolate chips; Chocolate Fruit = chocolate chips + bananas +
#   apple; Kale Tomato = kale + tomato; Kale Berry = kale + strawberries +
#   blueberries.
# - There is no plain smoothie in Table 1, so the base is abstract.
goals:
  - name: Smoothie
    abstract: true
    condition: >-
      (and (in water blender) (in yogurt blender) (in sugar blender)
           (blended blender) (served blender) (at-workspace glass))
    htn:
      id: root
      chain:
        - id: prep
          clique:
            - chain: ["(gather measuring_cup)", "(collect_water measuring_cup)"]
            - "(gather yogurt)"
            - "(gather sugar)"
            - "(gather glass)"
        - id: fill
          chain:
            - id: base
              clique:
                - "(pour water blender)"
                - "(pour yogurt blender)"
                - "(pour sugar blender)"
        - "(turn_on blender)"
        - "(blend blender)"
        - "(serve blender)"

  - name: Berry Smoothie
    extends: Smoothie
    insert:
      - into: prep
        nodes: ["(gather strawberries)", "(gather blueberries)"]
      - into: fill
        nodes:
          - id: extras
            clique: ["(pour strawberries blender)", "(pour blueberries blender)"]
    add_condition: "(and (in strawberries blender) (in blueberries blender))"

  - name: Fruit Smoothie
    extends: Smoothie
    insert:
      - into: prep
        nodes: ["(gather bananas)", "(gather apple)"]
      - into: fill
        nodes:
          - id: extras
            clique: ["(pour bananas blender)", "(pour apple blender)"]
    add_condition: "(and (in bananas blender) (in apple blender))"

  - name: Chocolate Smoothie
    extends: Smoothie
    insert:
      - into: prep
        nodes: ["(gather chocolate_chips)"]
      - into: fill
        nodes:
          - id: extras
            clique: ["(pour chocolate_chips blender)"]
    add_condition: "(and (in chocolate_chips blender))"

  - name: Chocolate Fruit Smoothie
    extends: Fruit Smoothie
    insert:
      - into: prep
        nodes: ["(gather chocolate_chips)"]
      - into: extras
        nodes: ["(pour chocolate_chips blender)"]
    add_condition: "(and (in chocolate_chips blender))"

  - name: Kale Tomato Smoothie
    extends: Smoothie
    insert:
      - into: prep
        nodes: ["(gather kale)", "(gather tomato)"]
      - into: fill
        nodes:
          - id: extras
            clique: ["(pour kale blender)", "(pour tomato blender)"]
    add_condition: "(and (in kale blender) (in tomato blender))"

  - name: Kale Berry Smoothie
    extends: Berry Smoothie
    insert:
      - into: prep
        nodes: ["(gather kale)"]
      - into: extras
        nodes: ["(pour kale blender)"]
    add_condition: "(and (in kale blender))"
