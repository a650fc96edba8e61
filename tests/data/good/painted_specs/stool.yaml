# htn_specs/README.md's wrap example on tests/data/good/painted/:
# Painted Stool = chain[clique[Stool, (fetch paint)], (apply paint seat)].
goals:
  - name: Seat Frame
    abstract: true
    condition: >-
      (and (attached front_legs seat) (attached back_legs seat)
           (fastened seat) (upright seat))
    htn:
      id: root
      chain:
        - id: prep
          clique: ["(fetch seat)", "(fetch front_legs)", "(fetch back_legs)"]
        - id: frame
          clique: ["(attach front_legs seat)", "(attach back_legs seat)"]
        - id: fasten
          choice:
            - chain: ["(fetch screwdriver)", "(tighten seat screwdriver)"]
            - chain: ["(fetch allen_key)", "(tighten seat allen_key)"]
        - "(flip seat)"

  - name: Stool
    extends: Seat Frame
    insert:
      - into: prep
        nodes: ["(fetch footrest)"]
      - into: root
        at: 2
        nodes: ["(attach footrest seat)"]
    add_condition: "(and (attached footrest seat))"

  - name: Painted Stool
    extends: Stool
    wrap:
      - {kind: clique, nodes: ["(fetch paint)"]}
      - {kind: chain, nodes: ["(apply paint seat)"]}
    add_condition: "(and (painted seat paint))"
