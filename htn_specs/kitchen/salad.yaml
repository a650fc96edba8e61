# Salad (Table 1): basic cucumber, lettuce, tomato, onion, kale, salt, oil;
# additional pasta, avocado, nuts, bananas, apple. Sec. 4.2: "adding ingredients
# like cucumber, lettuce, tomato, and onion into a bowl and mixing. Variations
# contain pasta, avocado, nuts, or fruits."
#
# Interpretation:
# - Gather the bowl, the serving spoon and the ingredients in any order; the
#   vegetables (and the variant's extras) go into the bowl in any order; then the
#   dressing (salt, oil) in any order; then (mix bowl) with the serving spoon. The
#   salad is assembled in the serving bowl, so there is no (serve ...).
# - Kale is a basic salad ingredient: (pour kale bowl) vs (pour kale blender)
#   (kale smoothies) is a CDP of this domain.
# - Pasta in a salad has to be cooked first: measuring cup, water from the sink
#   into the pan, stove on, pasta into the pan, (cook pasta); the cooked pasta then
#   goes into the bowl with the vegetables. (The pasta dish cooks its pasta in the
#   sauce instead, so (pour water pan) tells the two apart.)
# - "Fruit" = bananas + apple (the fruit of this row of Table 1).
# - "Veggie Salad" is the basic recipe, so the base is abstract.
goals:
  - name: Salad
    abstract: true
    condition: >-
      (and (in cucumber bowl) (in lettuce bowl) (in tomato bowl) (in onion bowl)
           (in kale bowl) (in salt bowl) (in oil bowl) (mixed bowl))
    htn:
      id: root
      chain:
        - id: prep
          clique:
            - "(gather bowl)"
            - "(gather serving_spoon)"
            - "(gather cucumber)"
            - "(gather lettuce)"
            - "(gather tomato)"
            - "(gather onion)"
            - "(gather kale)"
            - "(gather salt)"
            - "(gather oil)"
        - id: add
          clique:
            - "(pour cucumber bowl)"
            - "(pour lettuce bowl)"
            - "(pour tomato bowl)"
            - "(pour onion bowl)"
            - "(pour kale bowl)"
        - id: dressing
          clique: ["(pour salt bowl)", "(pour oil bowl)"]
        - "(mix bowl)"

  - name: Veggie Salad
    extends: Salad

  - name: Pasta Salad
    extends: Salad
    insert:
      - into: prep
        nodes:
          - id: boil_pasta
            chain:
              - clique:
                  - chain: ["(gather measuring_cup)", "(collect_water measuring_cup)", "(pour water pan)"]
                  - "(gather pasta)"
                  - "(turn_on stove)"
              - "(pour pasta pan)"
              - "(cook pasta)"
      - into: add
        nodes: ["(pour pasta bowl)"]
    add_condition: "(and (in water pan) (in pasta pan) (cooked pasta) (in pasta bowl))"

  - name: Avocado Salad
    extends: Salad
    insert:
      - into: prep
        nodes: ["(gather avocado)"]
      - into: add
        nodes: ["(pour avocado bowl)"]
    add_condition: "(and (in avocado bowl))"

  - name: Nut Avocado Salad
    extends: Avocado Salad
    insert:
      - into: prep
        nodes: ["(gather nuts)"]
      - into: add
        nodes: ["(pour nuts bowl)"]
    add_condition: "(and (in nuts bowl))"

  - name: Fruit Avocado Salad
    extends: Avocado Salad
    insert:
      - into: prep
        nodes: ["(gather bananas)", "(gather apple)"]
      - into: add
        nodes: ["(pour bananas bowl)", "(pour apple bowl)"]
    add_condition: "(and (in bananas bowl) (in apple bowl))"

  - name: Fruit Nut Salad
    extends: Salad
    insert:
      - into: prep
        nodes: ["(gather bananas)", "(gather apple)", "(gather nuts)"]
      - into: add
        nodes: ["(pour bananas bowl)", "(pour apple bowl)", "(pour nuts bowl)"]
    add_condition: "(and (in bananas bowl) (in apple bowl) (in nuts bowl))"

  - name: Pasta Fruit Nut Salad
    extends: Pasta Salad
    insert:
      - into: prep
        nodes: ["(gather bananas)", "(gather apple)", "(gather nuts)"]
      - into: add
        nodes: ["(pour bananas bowl)", "(pour apple bowl)", "(pour nuts bowl)"]
    add_condition: "(and (in bananas bowl) (in apple bowl) (in nuts bowl))"
