goals:
  - name: Water
    htn:
      chain:
        - "(gather water)"
