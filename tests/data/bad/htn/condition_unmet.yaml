goals:
  - name: Gathered
    condition: "(and (at-workspace oats) (at-workspace salt))"
    htn:
      chain:
        - "(gather oats)"
