# Chair vs stool (Sec. 1: "the steps for assembling a chair are similar to those
# for a stool"). Both start from the seat and the two leg frames; the chair gets a
# backrest, the stool a footrest. (fetch backrest) vs (fetch footrest) is the CDP
# between them, and (fetch seat) vs (fetch tabletop) the one against the table
# (table.yaml). The leg frames and both tools are shared by all three goals.
#
# The joints are tightened with either tool: a `choice` (HTN method
# alternatives), so each goal's policy bank is the union over both tools.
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

  # The backrest may go on before, between or after the leg frames.
  - name: Chair
    extends: Seat Frame
    insert:
      - into: prep
        nodes: ["(fetch backrest)"]
      - into: frame
        nodes: ["(attach backrest seat)"]
    add_condition: "(and (attached backrest seat))"

  # The footrest joins the legs, so it goes on after both leg frames: a new chain
  # element right after `frame` (index 2 of the root chain).
  - name: Stool
    extends: Seat Frame
    insert:
      - into: prep
        nodes: ["(fetch footrest)"]
      - into: root
        at: 2
        nodes: ["(attach footrest seat)"]
    add_condition: "(and (attached footrest seat))"
