# Table: the same leg frames and tools as the chair and the stool
# (seating.yaml), but attached to the tabletop; no backrest, no footrest.
#
# The tabletop is fetched first (it is the base everything is attached to). Each
# leg frame is then fetched and attached as one uninterrupted block, in either
# order (`interleave: false`): a table's frames are heavy, the human handles one
# at a time. The joints are tightened with either tool (a `choice`).
goals:
  - name: Table
    condition: >-
      (and (attached front_legs tabletop) (attached back_legs tabletop)
           (fastened tabletop) (upright tabletop))
    htn:
      chain:
        - "(fetch tabletop)"
        - clique:
            - chain: ["(fetch front_legs)", "(attach front_legs tabletop)"]
            - chain: ["(fetch back_legs)", "(attach back_legs tabletop)"]
          interleave: false
        - choice:
            - chain: ["(fetch screwdriver)", "(tighten tabletop screwdriver)"]
            - chain: ["(fetch allen_key)", "(tighten tabletop allen_key)"]
        - "(flip tabletop)"
