# Parfait (Table 1): basic yogurt, oats, sugar; additional strawberries,
# blueberries, nuts, chocolate chips. Sec. 4.2: "layering ingredients such as
# yogurt, oatmeal, and sugar in a glass. Variations may include adding fruits,
# nuts, or chocolate chips."
#
# Interpretation:
# - Everything is gathered first (glass, eating spoon, the measuring cup to portion
#   the oats, the ingredients), in any order; then the layers go into the glass in
#   the order yogurt, oats, sugar; toppings come last, in any order.
# - The parfait is not cooked, mixed or served: it is assembled in the glass.
# - It shares (gather eating_spoon), (gather oats), (gather measuring_cup) with
#   oatmeal; (gather sugar) vs (gather salt) is the paper's CDP between the two
#   (Sec. 4.4, Fig. cdp_sequence), and (gather glass) follows it.
# - "Fruit" = strawberries + blueberries.
goals:
  - name: Plain Parfait
    condition: >-
      (and (in yogurt glass) (in oats glass) (in sugar glass)
           (at-workspace eating_spoon))
    htn:
      id: root
      chain:
        - id: prep
          clique:
            - "(gather glass)"
            - "(gather eating_spoon)"
            - "(gather measuring_cup)"
            - "(gather yogurt)"
            - "(gather oats)"
            - "(gather sugar)"
        - id: layers
          chain: ["(pour yogurt glass)", "(pour oats glass)", "(pour sugar glass)"]

  # Variants add the toppings' gathers to `prep` and a `toppings` clique after the
  # layers.
  - name: Fruit Parfait
    extends: Plain Parfait
    insert:
      - into: prep
        nodes: ["(gather strawberries)", "(gather blueberries)"]
      - into: root
        nodes:
          - id: toppings
            clique: ["(pour strawberries glass)", "(pour blueberries glass)"]
    add_condition: "(and (in strawberries glass) (in blueberries glass))"

  - name: Fruit Nut Parfait
    extends: Fruit Parfait
    insert:
      - into: prep
        nodes: ["(gather nuts)"]
      - into: toppings
        nodes: ["(pour nuts glass)"]
    add_condition: "(and (in nuts glass))"

  - name: Fruit Chocolate Parfait
    extends: Fruit Parfait
    insert:
      - into: prep
        nodes: ["(gather chocolate_chips)"]
      - into: toppings
        nodes: ["(pour chocolate_chips glass)"]
    add_condition: "(and (in chocolate_chips glass))"

  - name: Nut Chocolate Parfait
    extends: Plain Parfait
    insert:
      - into: prep
        nodes: ["(gather nuts)", "(gather chocolate_chips)"]
      - into: root
        nodes:
          - id: toppings
            clique: ["(pour nuts glass)", "(pour chocolate_chips glass)"]
    add_condition: "(and (in nuts glass) (in chocolate_chips glass))"

  - name: Fruit Nut Chocolate Parfait
    extends: Fruit Nut Parfait
    insert:
      - into: prep
        nodes: ["(gather chocolate_chips)"]
      - into: toppings
        nodes: ["(pour chocolate_chips glass)"]
    add_condition: "(and (in chocolate_chips glass))"
