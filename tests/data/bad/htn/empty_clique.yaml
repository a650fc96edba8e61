goals:
  - name: Nothing
    htn:
      chain:
        - "(gather oats)"
        - clique: []
