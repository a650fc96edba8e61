# Two protocols on one tube. Precipitation needs ethanol; the PCR mix must not get
# any: a robot that adds ethanol while the human mixes PCR leaves no way to finish.
goals:
  - name: Buffered
    abstract: true
    condition: "(and (contains tube buffer))"
    htn:
      id: root
      chain:
        - "(add buffer tube)"

  - name: PCR Mix
    extends: Buffered
    insert:
      - into: root
        nodes:
          - clique: ["(add polymerase tube)", "(add primer tube)", "(add dntp tube)"]
    add_condition: "(and (contains tube polymerase) (not (contains tube ethanol)))"

  - name: Precipitation
    extends: Buffered
    insert:
      - into: root
        nodes: ["(add salt tube)", "(fetch ethanol)", "(add ethanol tube)"]
    add_condition: "(and (contains tube ethanol))"
