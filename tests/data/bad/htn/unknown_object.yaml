goals:
  - name: Berries
    htn:
      chain:
        - "(gather strawberies)"
