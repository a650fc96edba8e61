goals:
  - name: Nothing
    htn:
      chain: []
